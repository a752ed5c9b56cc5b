"""The compiled plant (flexjoint_core.compiled_plant, native kernel) against plant.FlexJointPlant.

Eq (30) at random states, whole runs of RK4 periods (states equal to ~1e-12), the same refusals; the energy
test of test_plant.py runs on both implementations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexjoint_core.compiled_plant import CompiledPlant, make_plant
from flexjoint_core.exceptions import ConfigError
from flexjoint_core.plant import FlexJointPlant, PlantState, static_equilibrium
from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import PlaneConstraint, SphereConstraint

THETA0 = np.deg2rad([-30.0, 120.0, -150.0])


@pytest.fixture(scope="module")
def robot():
    return paper_3r(mass_scale=1.1)  # not the defaults: the scaled inertias must come through


def surfaces(robot):
    x0 = robot.end_point(THETA0)
    return {
        "moving_plane": PlaneConstraint((0.0, 0.6, 0.8), 0.5, offset_rate_m_s=0.1),
        "sphere": SphereConstraint(x0 - np.array([0.3, 0.4, 0.0]), 0.5),
        "none": None,
    }


@pytest.mark.parametrize("surface", ["moving_plane", "sphere", "none"])
def test_accelerations_equal_the_python_plant(robot, surface):
    constraint = surfaces(robot)[surface]
    python = FlexJointPlant(robot, constraint, h_s=1e-3)
    compiled = CompiledPlant(robot, constraint, h_s=1e-3)
    rng = np.random.default_rng(21)
    for _ in range(5):
        theta = THETA0 + rng.uniform(-0.2, 0.2, 3)
        state = PlantState(
            theta, rng.normal(size=3), theta + rng.uniform(-0.02, 0.02, 3), rng.normal(size=3), 0.3
        )
        torque = rng.normal(scale=20.0, size=3)
        for mine, theirs in zip(
            compiled.accelerations(state, torque), python.accelerations(state, torque), strict=True
        ):
            assert mine.shape == theirs.shape
            assert np.abs(mine - theirs).max(initial=0.0) <= 1e-10 * max(1.0, np.abs(theirs).max(initial=0.0))
        assert np.abs(compiled.contact_force(state) - python.contact_force(state)).max(initial=0.0) <= 1e-9


@pytest.mark.parametrize("surface", ["moving_plane", "sphere", "none"])
@pytest.mark.parametrize("substeps", [1, 4])
def test_states_equal_the_python_plant_over_a_run(robot, surface, substeps):
    constraint = surfaces(robot)[surface]
    python = FlexJointPlant(robot, constraint, h_s=1e-3, substeps=substeps)
    compiled = make_plant(robot, constraint, h_s=1e-3, substeps=substeps)
    assert isinstance(compiled, CompiledPlant)
    a = b = static_equilibrium(robot, THETA0)
    worst = 0.0
    for k in range(300):  # 0.3 s of a torque that sets the arm moving
        torque = robot.gravity(THETA0) + 20.0 * np.sin(np.array([1.0, 2.0, 3.0]) * k * 1e-2)
        a, b = python.step(a, torque), compiled.step(b, torque)
        for field in ("theta", "theta_dot", "psi", "psi_dot"):
            worst = max(worst, float(np.abs(getattr(a, field) - getattr(b, field)).max()))
    assert (b.t_s, b.step) == (a.t_s, a.step) and abs(b.t_s - 0.3) < 1e-12
    assert np.abs(a.theta_dot).max() > 0.1  # it moved
    assert worst <= 1e-12, worst


def test_step_refuses_bad_torque_like_the_python_plant(robot):
    state = static_equilibrium(robot, THETA0)
    for bad in (np.array([1.0, math.nan, 0.0]), np.zeros(2)):
        messages = []
        for plant in (FlexJointPlant(robot, None, h_s=1e-3), CompiledPlant(robot, None, h_s=1e-3)):
            with pytest.raises(ValueError, match="torque") as info:
                plant.step(state, bad)
            messages.append(str(info.value))
        assert messages[0] == messages[1]


def test_step_leaves_the_input_state_unchanged(robot):
    plant = CompiledPlant(robot, surfaces(robot)["moving_plane"], h_s=1e-3)
    state = static_equilibrium(robot, THETA0)
    before = [getattr(state, f).copy() for f in ("theta", "theta_dot", "psi", "psi_dot")]
    after = plant.step(state, np.array([5.0, -3.0, 1.0]))
    assert all(
        np.array_equal(x, getattr(state, f))
        for x, f in zip(before, ("theta", "theta_dot", "psi", "psi_dot"), strict=True)
    )
    assert not np.array_equal(after.theta_dot, state.theta_dot)


def test_unknown_implementation_and_unsupported_constraint_refused(robot):
    with pytest.raises(ConfigError, match="implementation"):
        make_plant(robot, None, h_s=1e-3, implementation="matlab")

    class TiltedPlane(PlaneConstraint):
        pass

    with pytest.raises(ConfigError, match="implementation: got 'compiled'.*constraint TiltedPlane"):
        CompiledPlant(robot, TiltedPlane((1.0, 0.0, 0.0), 0.3), h_s=1e-3)
