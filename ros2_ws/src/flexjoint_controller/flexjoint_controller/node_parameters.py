"""Parameters of the controller and trajectory nodes beyond the core's tables (flexjoint_core.parameters
CONTROLLER, TRAJECTORY): ROS-shell concerns the in-process simulation does not read, so they are not in the
scenario files."""

from __future__ import annotations

from flexjoint_core.parameters import ParamSpec

AUTOSTART = ParamSpec(
    "autostart",
    True,
    "lifecycle: configure and activate at start (a refused parameter then exits 2); false: stay "
    "unconfigured until `ros2 lifecycle set /flexjoint_controller configure` (and `activate`)",
)
"""Declared at construction, before configure (it decides whether the node configures itself)."""

CONTROLLER_NODE = (
    ParamSpec(
        "watchdog_timeout_s",
        2.0,
        "no valid state for this long [s] (once one arrived): ERROR on /diagnostics and one holding command "
        "T = -K (theta - psi) of the last state; the next state restarts the controller bumplessly",
        lo=0.0,
        lo_open=True,
        hi=3600.0,
    ),
)
"""Parameters of the controller node beyond flexjoint_core.parameters.CONTROLLER (declared at configure)."""

TRAJECTORY_NODE = (
    ParamSpec(
        "trajectory.segments_path",
        "",
        "YAML file with the trajectory's segments (flexjoint_core.trajectory_file schema); "
        "empty: trajectory.kind and its parameters",
    ),
)
"""Parameters of the trajectory node beyond flexjoint_core.parameters.TRAJECTORY."""
