"""The generated n-joint chains, the joint-coordinate and stacked tasks, the chain scenario's closed loop."""

import numpy as np
import pytest

from flexjoint_bench.bench_core import Recording, replay_controller, run_chain
from flexjoint_core.chain_robot import (
    ChainSpec,
    JointStateKinematics,
    chain_axes,
    chain_setup,
    load_chain,
)
from flexjoint_core.exceptions import ConfigError
from flexjoint_core.robot_model import paper_3r
from flexjoint_core.surfaces import (
    AffinePointMap,
    JointCoordinatesTask,
    MapTerms,
    PlaneCoordinatesTask,
    StackedTask,
)


def test_three_joint_chain_is_the_paper_3r(tmp_path):
    chain, paper = load_chain(3, tmp_path), paper_3r()
    theta = np.deg2rad([-20.0, 100.0, -130.0])
    assert np.allclose(chain.mass_matrix(theta), paper.mass_matrix(theta), atol=1e-12)
    assert np.allclose(chain.end_point(theta), paper.end_point(theta), atol=1e-12)
    assert np.allclose(chain.K, paper.K) and np.allclose(chain.I_r, paper.I_r)
    assert np.allclose(chain.initial_pose, paper.initial_pose)


@pytest.mark.parametrize("n", [6, 7, 12])
def test_chains_keep_the_total_mass_and_reach_and_alternate_axes(tmp_path, n):
    robot = load_chain(n, tmp_path)
    assert robot.n == n
    mass = sum(robot.pin_model.inertias[i].mass for i in range(robot.pin_model.njoints))
    assert mass == pytest.approx(31.5)
    axes = chain_axes(n)
    assert axes[:3] == ["y", "z", "z"] and all(a != b for a, b in zip(axes[3:], axes[4:], strict=False))
    stretched = np.zeros(n)
    x = robot.end_point(stretched)
    assert np.linalg.norm(x - [0.0, 0.25, 0.0]) == pytest.approx(2.0)


def test_chain_spec_refuses_too_few_joints():
    with pytest.raises(ConfigError):
        ChainSpec(2)


def test_joint_coordinates_task_selects_joint_angles(tmp_path):
    robot = load_chain(6, tmp_path)
    theta = np.linspace(0.1, 0.6, 6)
    kin = robot.point_kinematics(theta, np.ones(6))
    assert isinstance(kin, JointStateKinematics)
    task = JointCoordinatesTask([3, 5], 6)
    terms = task.evaluate(kin, 0.0)
    assert np.array_equal(terms.value, theta[[3, 5]])
    assert np.array_equal(terms.jac, np.eye(6)[[3, 5]])
    assert not terms.rate.any() and not terms.jac_dot.any() and not terms.rate_dot.any()
    with pytest.raises(ValueError, match="3 joints, built for 6"):  # kinematics of another robot
        task.evaluate(paper_3r().point_kinematics(np.zeros(3), np.zeros(3)), 0.0)
    for bad in ([6], [1, 1], [-1]):
        with pytest.raises(ConfigError):
            JointCoordinatesTask(bad, 6)


def test_stacked_task_equals_its_parts_evaluated_alone(tmp_path):
    robot = load_chain(7, tmp_path)
    theta, theta_dot = np.linspace(-0.5, 0.7, 7), np.linspace(0.3, -0.2, 7)
    kin = robot.point_kinematics(theta, theta_dot)
    plane = PlaneCoordinatesTask([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    joints = JointCoordinatesTask(range(3, 7), 7)
    stacked = StackedTask([plane, joints])
    assert stacked.dim == 6 and not isinstance(stacked, AffinePointMap)  # the controller takes evaluate()
    out = MapTerms.zeros(6, 7)
    assert stacked.evaluate(kin, 0.0, out) is out
    a, b = plane.evaluate(kin, 0.0), joints.evaluate(kin, 0.0)
    for field in ("value", "jac", "rate", "jac_dot", "rate_dot"):
        assert np.array_equal(getattr(out, field), np.concatenate([getattr(a, field), getattr(b, field)]))


@pytest.mark.parametrize("n", [3, 6, 7, 12])
def test_task_and_constraint_rows_are_regular_at_the_initial_pose(tmp_path, n):
    s = chain_setup(n, tmp_path)
    kin = s.robot.point_kinematics(s.theta0, np.zeros(n))
    g, y = s.constraint.evaluate(kin, 0.0), s.task.evaluate(kin, 0.0)
    assert abs(g.value[0]) < 1e-12
    assert np.linalg.cond(np.vstack([g.jac, y.jac])) < 1e3
    assert len(s.trajectory.motion) == n - 1 and len(s.trajectory.force) == 1


def test_chain_closed_loop_tracks_and_replay_reproduces_the_torques(tmp_path):
    setup, rec, check = run_chain(6, tmp_path, duration_s=0.08)
    assert check["converged"], check["failure"]
    assert check["max_plane_error_mm"] < 1.0 and check["max_joint_coordinate_error_mrad"] < 1.0
    from flexjoint_bench.bench_core import chain_controller

    res = replay_controller(lambda: chain_controller(setup, rec.h_s), Recording(**vars(rec)), repeats=1)
    assert res["max_torque_deviation_from_run_nm"] == 0.0
    assert res["samples"] == rec.steps
