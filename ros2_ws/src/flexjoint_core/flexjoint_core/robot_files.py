"""Where robot description files come from, and locking URDF joints at fixed positions.

A robot file is named by a path or by a prefix that the loader resolves, so that a parameter file names no
absolute path:

    example-robot-data:panda_description/urdf/panda.urdf
        a file of the `example-robot-data` PyPI package (pinned in requirements/python.txt), installed as data
        under the environment's cmeel prefix: <site-packages>/cmeel.prefix/share/example-robot-data/robots/
    flexjoint_core:robots/panda_flexibility.yaml
        a file packaged with flexjoint_core (its robots/ and config/ folders)
    any other text
        a file path, absolute or relative to the working directory

Locking (`lock_joints`) turns joints into fixed ones at given positions with pinocchio.buildReducedModel,
e.g. a gripper's finger joints, so that the model's joints are the arm's.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import ConfigError

__all__ = [
    "EXAMPLE_ROBOT_DATA_PREFIX",
    "PACKAGE_PREFIX",
    "example_robot_data_dir",
    "lock_joints",
    "resolve_robot_file",
]

EXAMPLE_ROBOT_DATA_PREFIX = "example-robot-data:"
PACKAGE_PREFIX = "flexjoint_core:"
_PACKAGE_DIR = Path(__file__).resolve().parent
_ERD_SUBDIR = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def example_robot_data_dir() -> Path | None:
    """The `robots/` folder of the installed example-robot-data package, or None if it is not installed."""
    for entry in sys.path:
        candidate = Path(entry) / _ERD_SUBDIR
        if candidate.is_dir():
            return candidate
    return None


def resolve_robot_file(text: str | Path, field: str) -> Path:
    """The file a robot parameter names (see the module docstring); refuses a missing file naming `field`."""
    text = str(text)
    if text.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        base = example_robot_data_dir()
        if base is None:
            raise ConfigError(
                field,
                text,
                "a file of the example-robot-data package (not installed: pip install example-robot-data)",
            )
        path = base / text[len(EXAMPLE_ROBOT_DATA_PREFIX) :]
    elif text.startswith(PACKAGE_PREFIX):
        path = _PACKAGE_DIR / text[len(PACKAGE_PREFIX) :]
    else:
        path = Path(text)
    if not path.is_file():
        raise ConfigError(field, text, f"an existing file (looked for {path})")
    return path


def lock_joints(model: pin.Model, locked: Mapping[str, float], field: str = "locked_joints") -> pin.Model:
    """The model with the named joints fixed at the given positions [rad or m] (pinocchio.buildReducedModel).

    The other joints keep the neutral configuration as reference (it only places the fixed bodies, which
    depend on the locked joints' positions alone). Refuses a name that is not a joint of the model, or a
    joint with more than one coordinate, naming it and listing the model's joints.
    """
    if not locked:
        return model
    names = list(model.names[1:])
    q_ref = pin.neutral(model)
    ids = []
    for name, position in locked.items():
        if not model.existJointName(name):
            raise ConfigError(f"{field}.{name}", name, "a joint of the URDF: " + ", ".join(names))
        jid = model.getJointId(name)
        joint = model.joints[jid]
        if joint.nq != 1:
            raise ConfigError(f"{field}.{name}", name, "a 1-coordinate joint (revolute or prismatic)")
        value = float(position)
        if not np.isfinite(value):
            raise ConfigError(f"{field}.{name}", position, "a finite position [rad or m]")
        q_ref[joint.idx_q] = value
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref)
