"""RobotModel: the packaged 3R arm of section 4, Pinocchio terms, energies and configuration checks."""

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from flexjoint_core.exceptions import ConfigError, ConvergenceError
from flexjoint_core.robot_model import PAPER_3R_FLEXIBILITY, PAPER_3R_URDF, load_robot, paper_3r

THETA0 = np.deg2rad([-30.0, 120.0, -150.0])
G0 = 9.81


def closed_form_end_point(theta):
    t1, t2, t3 = theta
    r = math.cos(t2) + math.cos(t2 + t3)
    return np.array([r * math.cos(t1), 0.25 + math.sin(t2) + math.sin(t2 + t3), -r * math.sin(t1)])


def solve_ik(robot, target, theta, iterations=100):
    """Damped least squares on the end point; returns theta with |x - target| < 1e-12 or fails."""
    theta = np.array(theta, dtype=float)
    for _ in range(iterations):
        error = target - robot.end_point(theta)
        if np.linalg.norm(error) < 1e-12:
            return theta
        J = robot.point_kinematics(theta, np.zeros(3)).J
        theta = theta + J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(3), error)
    raise AssertionError(f"IK did not converge to {target}")


def paper_motion_poses(robot, count=12):
    """Poses along the paper's motion: on x1 = x1_0 from y = (0.616, 0.183) to (1.16, -0.28)."""
    x0 = robot.end_point(THETA0)
    poses, theta = [], THETA0
    for s in np.linspace(0.0, 1.0, count):
        y = (1.0 - s) * np.array([0.616, 0.183]) + s * np.array([1.16, -0.28])
        theta = solve_ik(robot, np.array([x0[0], y[0], y[1]]), theta)
        poses.append(theta)
    return poses


@pytest.fixture(scope="module")
def robot():
    return paper_3r()


# -- geometry and parameters of the packaged arm ----------------------------------------------------------


def test_end_point_at_paper_initial_pose(robot):
    x = robot.point_kinematics(THETA0, np.zeros(3)).x
    assert np.abs(x - np.array([0.3170, 0.6160, 0.1830])).max() < 1e-4
    assert np.allclose(robot.end_point(THETA0), x, atol=1e-15, rtol=0.0)


def test_end_point_matches_closed_form(robot):
    rng = np.random.default_rng(1)
    for theta in rng.uniform(-math.pi, math.pi, size=(20, 3)):
        assert np.abs(robot.end_point(theta) - closed_form_end_point(theta)).max() < 1e-12


def test_yaml_parameters_reach_the_model(robot):
    assert robot.n == 3
    assert robot.joint_names == ("joint1", "joint2", "joint3")
    assert robot.end_effector_frame == "end_effector"
    assert np.allclose(robot.initial_pose, THETA0, rtol=0.0, atol=1e-15)
    assert np.array_equal(robot.gravity_m_s2, [0.0, -G0, 0.0])
    assert np.array_equal(robot.K, [5000.0, 5000.0, 5000.0])
    assert np.array_equal(robot.D, np.zeros(3))
    # reflected rotor inertia I = r^2 I^r with r = 100
    assert np.allclose(robot.I_r, [0.4, 0.5, 0.23], rtol=1e-14, atol=0.0)
    assert np.array_equal(robot.D_r, np.zeros(3))
    assert np.array_equal(robot.flexibility.gear_ratio, [100.0, 100.0, 100.0])


def test_total_mass_includes_motor_point_masses(robot):
    assert abs(pin.computeTotalMass(robot.pin_model) - (18.0 + 8.6 + 4.3 + 0.4 + 0.2)) < 1e-12


def test_mass_matrix_and_gravity_by_hand_at_zero_pose(robot):
    # theta = 0: links 2 and 3 horizontal along x. Thin rods: m L^2 / 3 about an end, m L^2 / 12 about the
    # centre; motor 3 (0.2 kg) at C, 1 m from joint 2; motor 2 and link 1 lie on the joint 1 axis.
    m2, m3, mc = 8.6, 4.3, 0.2
    arm = m2 / 3.0 + mc * 1.0 + m3 / 12.0 + m3 * 1.5**2  # about joint 2 (and about the vertical axis)
    m23 = m3 / 12.0 + m3 * 0.5 * 1.5
    expected = np.array([[arm, 0.0, 0.0], [0.0, arm, m23], [0.0, m23, m3 / 3.0]])
    assert np.abs(robot.mass_matrix(np.zeros(3)) - expected).max() < 1e-12
    # gravity torques hold the horizontal arm up: positive on joints 2 and 3, zero on the vertical joint 1
    g_expected = G0 * np.array([0.0, m2 * 0.5 + mc * 1.0 + m3 * 1.5, m3 * 0.5])
    assert np.abs(robot.gravity(np.zeros(3)) - g_expected).max() < 1e-12


def test_gravity_torque_signs(robot):
    # G = dU/dtheta is the torque that holds the links. Joint 1 turns about the vertical: never loaded.
    # Joints 2 and 3 carry the links beyond them: G > 0 while those links point forward (cos > 0, raising
    # theta lifts them), G < 0 once they point backward past the vertical.
    forward = robot.gravity(np.deg2rad([20.0, 60.0, -30.0]))  # upper arm at 60 deg, forearm at 30 deg
    assert abs(forward[0]) < 1e-12 and forward[1] > 0.0 and forward[2] > 0.0
    backward = robot.gravity(np.deg2rad([20.0, 120.0, 60.0]))  # upper arm at 120 deg, forearm at 180 deg
    assert abs(backward[0]) < 1e-12 and backward[1] < 0.0 and backward[2] < 0.0
    # forearm exactly vertical: joint 3 unloaded
    assert abs(robot.gravity(np.deg2rad([0.0, 45.0, 45.0]))[2]) < 1e-12


def test_mass_matrix_spd_on_workspace_grid(robot):
    worst = math.inf
    for t1 in np.deg2rad([-60.0, -30.0, 0.0, 30.0, 60.0]):
        for t2 in np.deg2rad([30.0, 60.0, 90.0, 120.0, 150.0]):
            for t3 in np.deg2rad([-170.0, -130.0, -90.0, -50.0, -10.0]):
                M = robot.mass_matrix(np.array([t1, t2, t3]))
                assert np.array_equal(M, M.T)
                worst = min(worst, np.linalg.eigvalsh(M)[0])
    assert worst > 1e-3


def test_mass_matrix_spd_along_paper_motion(robot):
    poses = paper_motion_poses(robot)
    for theta in poses:
        M = robot.mass_matrix(theta)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M)[0] > 1e-2
        # the Jacobian stays regular along the motion (the paper assumes no singular positions)
        J = robot.point_kinematics(theta, np.zeros(3)).J
        assert np.linalg.svd(J, compute_uv=False)[-1] > 0.05
    assert abs(robot.end_point(poses[-1])[1] - 1.16) < 1e-10


def test_jacobian_and_its_derivative_against_finite_differences(robot):
    rng = np.random.default_rng(2)
    eps = 1e-6
    for _ in range(5):
        theta = THETA0 + rng.uniform(-0.5, 0.5, 3)
        theta_dot = rng.uniform(-2.0, 2.0, 3)
        kin = robot.point_kinematics(theta, theta_dot)
        J = kin.J.copy()
        # J columns = dx/dtheta_j
        for j in range(3):
            step = np.zeros(3)
            step[j] = eps
            dx = (robot.end_point(theta + step) - robot.end_point(theta - step)) / (2 * eps)
            assert np.abs(dx - J[:, j]).max() < 1e-8
        assert np.abs(kin.x_dot - J @ theta_dot).max() < 1e-14
        # J_dot = dJ/dtheta . theta_dot, by a central difference along theta_dot
        J_plus = robot.point_kinematics(theta + eps * theta_dot, theta_dot).J.copy()
        J_minus = robot.point_kinematics(theta - eps * theta_dot, theta_dot).J.copy()
        J_dot_fd = (J_plus - J_minus) / (2 * eps)
        J_dot = robot.point_kinematics(theta, theta_dot).J_dot
        assert np.abs(J_dot - J_dot_fd).max() < 1e-7
        assert np.abs(J_dot).max() > 0.1  # not trivially zero


def test_nonlinear_effects_equal_rnea_at_zero_acceleration(robot):
    # an independent Pinocchio model of the same URDF, with gravity set here
    model = pin.buildModelFromUrdf(str(PAPER_3R_URDF))
    model.gravity.linear = np.array([0.0, -G0, 0.0])
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        theta = rng.uniform(-math.pi, math.pi, 3)
        theta_dot = rng.uniform(-3.0, 3.0, 3)
        expected = pin.rnea(model, data, theta, theta_dot, np.zeros(3))
        assert np.abs(robot.nonlinear_effects(theta, theta_dot) - expected).max() < 1e-10
        assert np.abs(robot.nonlinear_effects(theta, np.zeros(3)) - robot.gravity(theta)).max() < 1e-12
        # Q - G is quadratic in theta_dot
        q1 = robot.nonlinear_effects(theta, theta_dot) - robot.gravity(theta)
        q2 = robot.nonlinear_effects(theta, 2.0 * theta_dot) - robot.gravity(theta)
        assert np.abs(q2 - 4.0 * q1).max() < 1e-10


def test_gravity_is_gradient_of_potential_energy(robot):
    rng = np.random.default_rng(4)
    eps = 1e-6
    for _ in range(5):
        theta = rng.uniform(-math.pi, math.pi, 3)
        grad = np.array(
            [
                (robot.potential_energy(theta + eps * e) - robot.potential_energy(theta - eps * e))
                / (2 * eps)
                for e in np.eye(3)
            ]
        )
        assert np.abs(grad - robot.gravity(theta)).max() < 1e-6
    # raising the arm raises the potential energy
    assert robot.potential_energy(np.deg2rad([0.0, 30.0, 0.0])) > robot.potential_energy(np.zeros(3))


def test_kinetic_energy_is_half_theta_dot_M_theta_dot(robot):
    theta, theta_dot = THETA0, np.array([0.4, -1.2, 2.0])
    model, data = robot.pin_model, robot.pin_model.createData()
    assert (
        abs(robot.kinetic_energy(theta, theta_dot) - pin.computeKineticEnergy(model, data, theta, theta_dot))
        < 1e-12
    )
    assert (
        abs(robot.kinetic_energy(theta, theta_dot) - 0.5 * theta_dot @ robot.mass_matrix(theta) @ theta_dot)
        < 1e-12
    )


def test_model_error_scales(robot):
    scaled = paper_3r(mass_scale=1.2, stiffness_scale=1.2, rotor_inertia_scale=0.5)
    rng = np.random.default_rng(5)
    theta = rng.uniform(-1.0, 1.0, 3)
    theta_dot = rng.uniform(-1.0, 1.0, 3)
    assert np.allclose(scaled.mass_matrix(theta), 1.2 * robot.mass_matrix(theta), rtol=1e-13, atol=1e-13)
    assert np.allclose(
        scaled.nonlinear_effects(theta, theta_dot),
        1.2 * robot.nonlinear_effects(theta, theta_dot),
        rtol=1e-12,
    )
    assert np.allclose(scaled.K, 1.2 * robot.K, rtol=1e-15)
    assert np.allclose(scaled.I_r, 0.5 * robot.I_r, rtol=1e-15)
    assert np.allclose(scaled.end_point(theta), robot.end_point(theta), rtol=0.0, atol=1e-15)  # geometry kept


def test_returned_shapes(robot):
    kin = robot.point_kinematics(THETA0, np.ones(3))
    assert kin.x.shape == (3,) and kin.x_dot.shape == (3,)
    assert kin.J.shape == (3, 3) and kin.J_dot.shape == (3, 3)
    assert robot.mass_matrix(THETA0).shape == (3, 3)
    assert robot.nonlinear_effects(THETA0, np.ones(3)).shape == (3,)
    # returned arrays are not views into Pinocchio's data: a later call does not overwrite them
    M, Q, G = robot.mass_matrix(THETA0), robot.nonlinear_effects(THETA0, np.ones(3)), robot.gravity(THETA0)
    kept = [a.copy() for a in (kin.x, kin.x_dot, kin.J, kin.J_dot, M, Q, G)]
    robot.point_kinematics(np.zeros(3), np.zeros(3))
    robot.mass_matrix(np.zeros(3))
    robot.nonlinear_effects(np.zeros(3), np.zeros(3))
    robot.gravity(np.zeros(3))
    for before, after in zip(kept, (kin.x, kin.x_dot, kin.J, kin.J_dot, M, Q, G), strict=True):
        assert np.array_equal(before, after)


# -- errors ----------------------------------------------------------------------------------------------


def test_config_error_message_and_data():
    err = ConfigError("joints.joint1.stiffness_n_m_per_rad", -1.0, "a finite number > 0")
    assert str(err) == "joints.joint1.stiffness_n_m_per_rad: got -1.0; accepted: a finite number > 0"
    assert isinstance(err, ValueError)
    assert (err.field, err.value, err.accepted) == (
        "joints.joint1.stiffness_n_m_per_rad",
        -1.0,
        "a finite number > 0",
    )
    long = str(ConfigError("v", np.arange(100.0).reshape(10, 10), "x"))
    assert "\n" not in long and len(long) < 200


def test_convergence_error_data():
    err = ConvergenceError(iterations=20, residual=1e-6, tolerance=1e-10, step=51)
    assert isinstance(err, RuntimeError)
    assert (err.iterations, err.residual, err.tolerance, err.step) == (20, 1e-6, 1e-10, 51)
    assert "step 51" in str(err) and "20 iterations" in str(err)


def _write_yaml(tmp_path, mutate):
    doc = yaml.safe_load(PAPER_3R_FLEXIBILITY.read_text())
    mutate(doc)
    path = tmp_path / "flex.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _set(path, value):
    def mutate(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _delete(path):
    def mutate(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (_set(("joints", "joint2", "stiffness_n_m_per_rad"), 0.0), "joints.joint2.stiffness_n_m_per_rad"),
        (_set(("joints", "joint1", "stiffness_n_m_per_rad"), -5000.0), "joints.joint1.stiffness_n_m_per_rad"),
        (_set(("joints", "joint3", "rotor_inertia_kg_m2"), 0.0), "joints.joint3.rotor_inertia_kg_m2"),
        (_set(("joints", "joint3", "gear_ratio"), -100.0), "joints.joint3.gear_ratio"),
        (_set(("joints", "joint1", "damping_n_m_s_per_rad"), -0.1), "joints.joint1.damping_n_m_s_per_rad"),
        (
            _set(("joints", "joint1", "rotor_damping_n_m_s_per_rad"), -0.1),
            "joints.joint1.rotor_damping_n_m_s_per_rad",
        ),
        (
            _set(("joints", "joint2", "stiffness_n_m_per_rad"), float("nan")),
            "joints.joint2.stiffness_n_m_per_rad",
        ),
        (
            _set(("joints", "joint2", "rotor_inertia_kg_m2"), float("inf")),
            "joints.joint2.rotor_inertia_kg_m2",
        ),
        (_set(("joints", "joint2", "gear_ratio"), "fast"), "joints.joint2.gear_ratio"),
        (_set(("joints", "joint2", "stifness_n_m_per_rad"), 1.0), "joints.joint2.stifness_n_m_per_rad"),
        (_delete(("joints", "joint2", "damping_n_m_s_per_rad")), "joints.joint2.damping_n_m_s_per_rad"),
        (_delete(("joints", "joint3")), "joints.joint3"),
        (_set(("joints", "joint4"), {}), "joints.joint4"),
        (_set(("initial_pose_deg",), [-30.0, 120.0]), "initial_pose_deg"),
        (_set(("initial_pose_deg",), [-30.0, float("nan"), -150.0]), "initial_pose_deg[1]"),
        (_set(("gravity_m_s2",), [0.0, -9.81]), "gravity_m_s2"),
        (_delete(("gravity_m_s2",)), "gravity_m_s2"),
        (_set(("end_effector_frame",), "tool0"), "end_effector_frame"),
        (_set(("extra",), 1), "extra"),
    ],
)
def test_bad_flexibility_yaml_refused(tmp_path, mutate, field):
    path = _write_yaml(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_robot(PAPER_3R_URDF, path)
    assert info.value.field == field
    assert str(info.value).startswith(field + ": got ")


def test_exponent_without_dot_is_a_number(tmp_path):
    path = tmp_path / "flex.yaml"
    path.write_text(
        PAPER_3R_FLEXIBILITY.read_text().replace("rotor_inertia_kg_m2: 4.0e-5", "rotor_inertia_kg_m2: 4e-5")
    )
    assert "4e-5" in path.read_text()
    assert abs(load_robot(PAPER_3R_URDF, path).I_r[0] - 0.4) < 1e-15


def test_missing_and_malformed_files_refused(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(tmp_path / "missing.urdf", PAPER_3R_FLEXIBILITY)
    assert info.value.field == "urdf_path"
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ConfigError) as info:
        load_robot(bad, PAPER_3R_FLEXIBILITY)
    assert info.value.field == "urdf_path"
    nan_mass = tmp_path / "nan_mass.urdf"
    nan_mass.write_text(PAPER_3R_URDF.read_text().replace('<mass value="8.8"/>', '<mass value="nan"/>'))
    assert "nan" in nan_mass.read_text()
    with pytest.raises(ConfigError) as info:
        load_robot(nan_mass, PAPER_3R_FLEXIBILITY)
    assert info.value.field == "urdf.links.link2.mass.value"
    inf_origin = tmp_path / "inf_origin.urdf"
    inf_origin.write_text(
        PAPER_3R_URDF.read_text().replace('<origin xyz="1 0 0" rpy="0 0 0"/>', '<origin xyz="inf 0 0"/>', 1)
    )
    with pytest.raises(ConfigError) as info:
        load_robot(inf_origin, PAPER_3R_FLEXIBILITY)
    assert info.value.field == "urdf.joints.joint3.origin.xyz"
    with pytest.raises(ConfigError) as info:
        load_robot(PAPER_3R_URDF, tmp_path / "missing.yaml")
    assert info.value.field == "flexibility_yaml_path"
    broken = tmp_path / "broken.yaml"
    broken.write_text("joints: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_robot(PAPER_3R_URDF, broken)
    assert info.value.field == "flexibility_yaml_path"


def test_masses_on_fixed_links_are_kept(tmp_path, robot):
    # a massive base (carried by the world) and a 0.5 kg point mass on the fixed end-effector link at A
    point = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    text = PAPER_3R_URDF.read_text()
    text = text.replace(
        '<link name="base_link"/>',
        f'<link name="base_link"><inertial><mass value="5"/>{point}</inertial></link>',
    )
    text = text.replace(
        '<link name="end_effector"/>',
        f'<link name="end_effector"><inertial><mass value="0.5"/>{point}</inertial></link>',
    )
    urdf = tmp_path / "loaded.urdf"
    urdf.write_text(text)
    loaded = load_robot(urdf, PAPER_3R_FLEXIBILITY)
    extra = loaded.mass_matrix(np.zeros(3)) - robot.mass_matrix(np.zeros(3))
    # 0.5 kg at 2 m from joints 1 and 2 and 1 m from joint 3 (arm along x)
    assert np.abs(extra - 0.5 * np.array([[4.0, 0.0, 0.0], [0.0, 4.0, 2.0], [0.0, 2.0, 1.0]])).max() < 1e-12


def test_non_revolute_joint_refused(tmp_path):
    urdf = tmp_path / "prismatic.urdf"
    urdf.write_text(
        PAPER_3R_URDF.read_text().replace('name="joint3" type="revolute"', 'name="joint3" type="prismatic"')
    )
    with pytest.raises(ConfigError) as info:
        load_robot(urdf, PAPER_3R_FLEXIBILITY)
    assert info.value.field == "urdf.joints.joint3"


def test_unknown_end_effector_frame_refused():
    with pytest.raises(ConfigError) as info:
        load_robot(PAPER_3R_URDF, PAPER_3R_FLEXIBILITY, end_effector_frame="tool0")
    assert info.value.field == "end_effector_frame"
    assert "end_effector" in info.value.accepted
    # an explicit, existing frame overrides the YAML's
    assert (
        load_robot(PAPER_3R_URDF, PAPER_3R_FLEXIBILITY, end_effector_frame="link3").end_effector_frame
        == "link3"
    )


@pytest.mark.parametrize("name", ["mass_scale", "stiffness_scale", "rotor_inertia_scale"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_scales_refused(name, value):
    with pytest.raises(ConfigError) as info:
        paper_3r(**{name: value})
    assert info.value.field == name
