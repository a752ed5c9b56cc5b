"""Plant: eq (30), the contact force, the RK4 integrator, energy conservation and static equilibrium."""

import math

import numpy as np
import pytest
import yaml

from flexjoint_core.compiled_plant import make_plant
from flexjoint_core.contact import constrained_accelerations, contact_force
from flexjoint_core.exceptions import ConfigError
from flexjoint_core.plant import FlexJointPlant, PlantState, static_equilibrium
from flexjoint_core.robot_model import PAPER_3R_FLEXIBILITY, PAPER_3R_URDF, load_robot, paper_3r
from flexjoint_core.surfaces import PlaneConstraint, SphereConstraint, paper_plane_task

THETA0 = np.deg2rad([-30.0, 120.0, -150.0])


@pytest.fixture(scope="module")
def robot():
    return paper_3r()


def consistent_velocity(robot, constraint, theta, rng, speed):
    """A random theta_dot of norm `speed` in the null space of E (E theta_dot = 0 at theta)."""
    kin = robot.point_kinematics(theta, np.zeros(robot.n))
    E = constraint.evaluate(kin, 0.0).jac
    v = rng.normal(size=robot.n)
    v -= E.T @ np.linalg.solve(E @ E.T, E @ v)
    return speed * v / np.linalg.norm(v)


def random_state(robot, rng):
    theta = THETA0 + rng.uniform(-0.2, 0.2, 3)
    return PlantState(
        theta, rng.normal(size=3), theta + rng.uniform(-0.02, 0.02, 3), rng.normal(size=3), 0.3, 0
    )


# -- contact force and eq (30) ----------------------------------------------------------------------------


@pytest.mark.parametrize("m", [0, 1, 2])
def test_contact_force_matches_a_direct_kkt_solve(m):
    rng = np.random.default_rng(10 + m)
    A = rng.normal(size=(3, 3))
    M = A @ A.T + 3.0 * np.eye(3)
    E = rng.normal(size=(m, 3))
    f = rng.normal(size=3)
    bias = rng.normal(size=m)
    kkt = np.block([[M, E.T], [E, np.zeros((m, m))]])
    expected = np.linalg.solve(kkt, np.concatenate((f, -bias)))
    theta_dd, lam = constrained_accelerations(M, E, f, bias)
    assert lam.shape == (m,)
    assert np.allclose(theta_dd, expected[:3], rtol=1e-12, atol=1e-12)
    assert np.allclose(lam, expected[3:], rtol=1e-12, atol=1e-12)
    assert np.array_equal(contact_force(M, E, f, bias), lam)


def test_contact_force_refuses_a_non_positive_definite_mass_matrix():
    with pytest.raises(np.linalg.LinAlgError):
        contact_force(np.diag([1.0, -1.0, 1.0]), np.ones((1, 3)), np.zeros(3), np.zeros(1))


def test_accelerations_satisfy_eq_30(robot):
    rng = np.random.default_rng(11)
    plane = PlaneConstraint((0.0, 0.6, 0.8), 0.5, offset_rate_m_s=0.1)
    plant = FlexJointPlant(robot, plane, h_s=1e-3)
    for _ in range(3):
        state = random_state(robot, rng)
        torque = rng.normal(scale=20.0, size=3)
        theta_dd, psi_dd, lam = plant.accelerations(state, torque)
        theta, theta_dot, psi, psi_dot = state.theta, state.theta_dot, state.psi, state.psi_dot
        M = robot.mass_matrix(theta)
        Q = robot.nonlinear_effects(theta, theta_dot)
        kin = robot.point_kinematics(theta, theta_dot)
        g = plane.evaluate(kin, state.t_s)
        elastic = robot.K * (theta - psi) + robot.D * (theta_dot - psi_dot)
        # rows of eq (30), written out independently of the plant
        assert np.abs(M @ theta_dd + g.jac.T @ lam + Q + elastic).max() < 1e-9
        assert np.abs(robot.I_r * psi_dd - (torque - robot.D_r * psi_dot + elastic)).max() < 1e-9
        assert np.abs(g.jac @ theta_dd + g.jac_dot @ theta_dot + g.rate_dot).max() < 1e-12
        assert np.array_equal(plant.contact_force(state), lam)
        assert np.abs(lam).max() > 1e-3


# -- integration ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("implementation", ["python", "compiled"])
@pytest.mark.parametrize("surface", ["plane", "sphere", "none"])
def test_energy_is_conserved_without_torque_and_damping(robot, surface, implementation):
    # From the static equilibrium at theta_0 with T = 0: the springs are released and the robot moves
    # (rotors swing at ~100 rad/s, the arm sags), plus a small random velocity consistent with the constraint.
    x0 = robot.end_point(THETA0)
    constraint = {
        "plane": paper_plane_task(robot, THETA0)[0],
        "sphere": SphereConstraint(x0 - np.array([0.3, 0.4, 0.0]) / 0.5 * 0.8, 0.8),  # through x0
        "none": None,
    }[surface]
    plant = make_plant(robot, constraint, h_s=1e-3, implementation=implementation)
    state = static_equilibrium(robot, THETA0)
    rng = np.random.default_rng(12)
    if constraint is None:
        state.theta_dot = 0.5 * rng.normal(size=3) / math.sqrt(3.0)
    else:
        assert plant.constraint_violation(state) < 1e-15
        state.theta_dot = consistent_velocity(robot, constraint, THETA0, rng, 0.5)
    state.psi_dot = state.theta_dot.copy()
    e0 = plant.energy(state)["total"]
    drift, moving, violation = 0.0, 0.0, 0.0
    torque = np.zeros(3)
    for _ in range(1000):  # 1 s at h = 1 ms, 4 RK4 substeps
        state = plant.step(state, torque)
        energy = plant.energy(state)
        drift = max(drift, abs(energy["total"] - e0))
        moving = max(moving, energy["link_kinetic"] + energy["rotor_kinetic"])
        violation = max(violation, plant.constraint_violation(state))
    assert abs(state.t_s - 1.0) < 1e-12 and state.step == 1000
    assert moving > 0.1  # J: the test exercises real motion
    # measured max |E(t) - E(0)|: 6.1e-9 J (plane), 5.5e-9 J (sphere), 7.8e-9 J (none), against peak
    # kinetic energies of 3.9 J, 144 J, 170 J (the arm falls) and E(0) ~ 120 J (gravity potential about the
    # origin): drift / E(0) <= 6.5e-11, drift / kinetic <= 1.6e-9; |g| <= 2.1e-13 m (plane),
    # 6.2e-13 m (sphere)
    assert drift / abs(e0) < 3e-10
    assert drift / moving < 1e-8
    assert violation < 3e-12


def test_rk4_converges_at_fourth_order(robot):
    constraint = paper_plane_task(robot, THETA0)[0]
    start = static_equilibrium(robot, THETA0)
    start.theta_dot = consistent_velocity(robot, constraint, THETA0, np.random.default_rng(13), 1.0)
    torque = np.array([5.0, -30.0, 10.0])

    def final(substeps):
        plant = FlexJointPlant(robot, constraint, h_s=1e-3, substeps=substeps)
        state = start
        for _ in range(50):
            state = plant.step(state, torque)
        return np.concatenate((state.theta, state.theta_dot, state.psi, state.psi_dot))

    reference = final(16)
    err1 = np.abs(final(1) - reference).max()
    err2 = np.abs(final(2) - reference).max()
    # halving the step divides the error by ~2^4 = 16 (measured: 16.0)
    assert 12.0 < err1 / err2 < 20.0


def test_static_equilibrium_stays_static(robot):
    constraint = paper_plane_task(robot, THETA0)[0]
    plant = FlexJointPlant(robot, constraint, h_s=1e-3)
    start = static_equilibrium(robot, THETA0)
    assert start.t_s == 0.0 and start.step == 0
    assert np.array_equal(start.theta_dot, np.zeros(3)) and np.array_equal(start.psi_dot, np.zeros(3))
    # eq (1) at rest with lambda = 0: G + K (theta - psi) = 0; eq (2) at rest: T = -K (theta - psi) = G
    torque = robot.K * (start.psi - start.theta)
    assert np.abs(torque - robot.gravity(THETA0)).max() < 1e-9
    assert np.abs(plant.contact_force(start)).max() < 1e-9
    state, worst_angle, worst_rate, worst_force = start, 0.0, 0.0, 0.0
    for _ in range(500):
        state = plant.step(state, torque)
        worst_angle = max(
            worst_angle, np.abs(state.theta - start.theta).max(), np.abs(state.psi - start.psi).max()
        )
        worst_rate = max(worst_rate, np.abs(state.theta_dot).max(), np.abs(state.psi_dot).max())
        worst_force = max(worst_force, np.abs(plant.contact_force(state)).max())
    # measured: 0 rad (below one ulp of theta), 1.8e-13 rad/s, 1.6e-12 N
    assert worst_angle < 1e-12
    assert worst_rate < 1e-10
    assert worst_force < 1e-9


def test_moving_plane_is_followed(robot):
    rate = 0.05  # m/s along the normal
    x0 = robot.end_point(THETA0)
    plane = PlaneConstraint((1.0, 0.0, 0.0), float(x0[0]), offset_rate_m_s=rate)
    plant = FlexJointPlant(robot, plane, h_s=1e-3)
    state = static_equilibrium(robot, THETA0)
    E = robot.point_kinematics(THETA0, np.zeros(3)).J[:1]
    state.theta_dot = E.T @ np.linalg.solve(E @ E.T, [rate])  # E theta_dot + G = 0 with G = -rate
    state.psi_dot = state.theta_dot.copy()
    torque = robot.gravity(THETA0)
    worst = 0.0
    for _ in range(300):
        state = plant.step(state, torque)
        worst = max(worst, plant.constraint_violation(state))
    assert abs(robot.end_point(state.theta)[0] - (x0[0] + rate * 0.3)) < 1e-11
    assert worst < 1e-11


def test_damping_dissipates_energy(robot, tmp_path):
    doc = yaml.safe_load(PAPER_3R_FLEXIBILITY.read_text())
    for entry in doc["joints"].values():
        entry["damping_n_m_s_per_rad"] = 5.0
        entry["rotor_damping_n_m_s_per_rad"] = 1e-4
    path = tmp_path / "damped.yaml"
    path.write_text(yaml.safe_dump(doc))
    damped = load_robot(PAPER_3R_URDF, path)
    assert np.allclose(damped.D_r, 1.0, rtol=1e-12)  # r^2 D^r
    constraint = paper_plane_task(damped, THETA0)[0]
    plant = FlexJointPlant(damped, constraint, h_s=1e-3)
    state = static_equilibrium(damped, THETA0)
    previous = plant.energy(state)["total"]
    first = previous
    for _ in range(200):
        state = plant.step(state, np.zeros(3))
        energy = plant.energy(state)["total"]
        assert energy <= previous + 1e-9
        previous = energy
    assert first - previous > 1e-3


def test_step_returns_a_new_state(robot):
    plant = FlexJointPlant(robot, paper_plane_task(robot, THETA0)[0], h_s=2e-3, substeps=1)
    start = static_equilibrium(robot, THETA0)
    before = start.psi.copy()
    state = plant.step(start, np.zeros(3))
    assert np.array_equal(start.psi, before) and start.step == 0
    assert state.step == 1 and state.t_s == 2e-3
    assert not np.array_equal(state.psi_dot, start.psi_dot)


def test_energy_terms(robot):
    """plant.energy against terms computed another way: the link kinetic energy from Pinocchio's
    computeKineticEnergy (the bodies' spatial velocities and inertias, not the CRBA mass matrix the plant
    uses), the gravity potential from the whole robot's centre of mass (-m_total g . c), checked also as the
    potential of the RNEA gravity torques G = dU/dtheta; rotor and spring terms by hand from the paper's
    values (r^2 I^r = 0.4, 0.5, 0.23 kg m^2, K = 5000 N m/rad)."""
    import pinocchio as pin

    plant = FlexJointPlant(robot, None, h_s=1e-3)
    theta_dot = np.array([0.1, 0.2, 0.3])
    state = PlantState(THETA0, theta_dot, THETA0 - 0.01, np.array([1.0, -1.0, 2.0]))
    energy = plant.energy(state)
    assert abs(energy["rotor_kinetic"] - 0.5 * (0.4 * 1.0 + 0.5 * 1.0 + 0.23 * 4.0)) < 1e-12
    assert abs(energy["spring"] - 0.5 * 3 * 5000.0 * 1e-4) < 1e-12
    model = robot.pin_model
    data = model.createData()
    link_kinetic = pin.computeKineticEnergy(model, data, THETA0, theta_dot)
    assert link_kinetic > 1e-3
    assert abs(energy["link_kinetic"] - link_kinetic) < 1e-12 * max(1.0, link_kinetic)
    com = pin.centerOfMass(model, data, THETA0)
    total_mass = sum(inertia.mass for inertia in model.inertias)
    gravity_potential = -total_mass * float(model.gravity.linear @ com)
    assert abs(energy["gravity"] - gravity_potential) < 1e-9
    # G(theta) = dU/dtheta: central differences of the energy's gravity term against the RNEA torques
    step = 1e-6
    def potential(theta):
        return plant.energy(PlantState(theta, theta_dot, THETA0, np.zeros(3)))["gravity"]

    grad = np.array([(potential(THETA0 + step * e) - potential(THETA0 - step * e)) / (2 * step)
                     for e in np.eye(3)])
    assert np.abs(grad - robot.gravity(THETA0)).max() < 1e-6 * np.abs(robot.gravity(THETA0)).max()
    parts = link_kinetic + energy["rotor_kinetic"] + energy["spring"] + gravity_potential
    assert abs(energy["total"] - parts) < 1e-9


# -- configuration ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"h_s": 0.0}, "h_s"),
        ({"h_s": -1e-3}, "h_s"),
        ({"h_s": math.nan}, "h_s"),
        ({"h_s": math.inf}, "h_s"),
        ({"h_s": "1e-3"}, "h_s"),
        ({"h_s": 1e-3, "substeps": 0}, "substeps"),
        ({"h_s": 1e-3, "substeps": 1.5}, "substeps"),
        ({"h_s": 1e-3, "substeps": True}, "substeps"),
    ],
)
def test_bad_plant_configuration_refused(robot, kwargs, field):
    with pytest.raises(ConfigError) as info:
        FlexJointPlant(robot, None, **kwargs)
    assert info.value.field == field


def test_bad_torque_and_pose_refused(robot):
    plant = FlexJointPlant(robot, None, h_s=1e-3)
    state = static_equilibrium(robot, THETA0)
    with pytest.raises(ValueError):
        plant.step(state, np.array([0.0, math.nan, 0.0]))
    with pytest.raises(ValueError):
        plant.step(state, np.zeros(2))
    with pytest.raises(ConfigError) as info:
        static_equilibrium(robot, np.zeros(2))
    assert info.value.field == "theta0"
