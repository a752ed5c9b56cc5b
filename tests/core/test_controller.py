"""The controller of section 3 on the paper's 3R example, in process (no ROS).

These tests check what the paper predicts: with no model error and the measured force, the closed loop obeys
the linear error dynamics (12) and (13); commands stay continuous across trajectory discontinuities; the
functional iteration (29) converges in a few iterations; and the consistent force source returns Gamma_k.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from flexjoint_core.assembly import build_controller, build_plant, build_trajectory
from flexjoint_core.controller import ControllerConfig
from flexjoint_core.exceptions import ConfigError, ConvergenceError
from flexjoint_core.gains import Gains
from flexjoint_core.simulation import load_params, simulate

H = 0.001
BOUNDARY_TIMES = (0.05, 0.55, 0.6)


@functools.cache
def run(scenario: str, duration: float = 0.8, **controller) -> object:
    over = {"flexjoint_plant": {"duration_s": duration}, "flexjoint_controller": dict(controller)}
    return simulate(scenario, over)


def _rk4(f, x0, t):
    """Fixed-step RK4 of x' = f(t, x) on the grid t (independent of the plant's integrator)."""
    x = np.zeros((len(t), len(x0)))
    x[0] = x0
    for i in range(len(t) - 1):
        dt = t[i + 1] - t[i]
        a = f(t[i], x[i])
        b = f(t[i] + dt / 2, x[i] + dt / 2 * a)
        c = f(t[i] + dt / 2, x[i] + dt / 2 * b)
        d = f(t[i + 1], x[i] + dt * c)
        x[i + 1] = x[i] + dt / 6 * (a + 2 * b + 2 * c + d)
    return x


def _linear_closed_loop(res, gains: Gains, traj, t_end: float, dt: float = 1e-4):
    """Independent simulation of the error dynamics (12), (13) written for y and lambda:
    y'''' = y_d'''' + C1 (y_d''' - y''') + C2 (y_d'' - y'') + C3 (y_d' - y') + C4 (y_d - y)
    lam''  = lam_d'' + B1 (lam_d' - lam') + B2 (lam_d - lam)
    from the measured initial state (at rest), with continuous states across segment boundaries."""
    C, B = gains.C, gains.B
    n_y = C.shape[1]

    def f(t, x):
        yd = traj.motion_derivatives(t)
        ld = traj.force_derivatives(t)
        y, y1, y2, y3 = x[0:n_y], x[n_y : 2 * n_y], x[2 * n_y : 3 * n_y], x[3 * n_y : 4 * n_y]
        lam, lam1 = x[4 * n_y], x[4 * n_y + 1]
        y4 = yd[4] + C[0] * (yd[3] - y3) + C[1] * (yd[2] - y2) + C[2] * (yd[1] - y1) + C[3] * (yd[0] - y)
        lam2 = ld[2, 0] + B[0, 0] * (ld[1, 0] - lam1) + B[1, 0] * (ld[0, 0] - lam)
        return np.concatenate([y1, y2, y3, y4, [lam1, lam2]])

    x0 = np.concatenate([res.y[0], np.zeros(3 * n_y), [res.contact_force[0, 0], 0.0]])
    t = np.arange(0.0, t_end + dt / 2, dt)
    x = _rk4(f, x0, t)
    return t, x[:, :n_y], x[:, 4 * n_y]


def _deviation_from_error_dynamics(h: float, duration: float = 0.3):
    over = {
        "flexjoint_plant": {"duration_s": duration, "h_s": h},
        "flexjoint_controller": {"h_s": h},
        "flexjoint_trajectory": {"h_s": h},
    }
    res = simulate("ideal", over)
    traj = build_trajectory(load_params("ideal")["flexjoint_trajectory"])
    gains = Gains.itae(np.full(2, 50.0), np.full(1, 600.0), integral=False)
    t_ode, y_ode, lam_ode = _linear_closed_loop(res, gains, traj, res.t[-1], dt=min(h / 4, 1e-4))
    y_ref = np.column_stack([np.interp(res.t, t_ode, y_ode[:, i]) for i in range(2)])
    lam_ref = np.interp(res.t, t_ode, lam_ode)
    e_ode = res.y_desired - y_ref
    return (
        np.abs(res.y - y_ref).max(),
        np.abs(e_ode).max(),
        np.abs(res.contact_force[:, 0] - lam_ref).max(),
        res,
    )


def test_ideal_position_error_follows_error_dynamics_12():
    """The plant's y against an independent RK4 solution of (12) from the same initial error.

    The discrete controller lags (12) by O(h): at h = 1 ms the deviation is 1.39 mm against the 44 mm initial
    step (3.2 %), at 0.5 ms 0.69 mm: it halves with h, i.e. the closed loop converges to (12) as h -> 0."""
    dev_1ms, scale, _, res = _deviation_from_error_dynamics(1e-3)
    dev_05ms, _, _, _ = _deviation_from_error_dynamics(5e-4)
    assert load_params("ideal")["flexjoint_controller"]["force_source"] == "measured"
    assert scale > 0.04  # the initial step of y1: 0.66 - 0.6160 m
    assert dev_1ms < 0.05 * scale, (dev_1ms, scale)
    assert 0.4 < dev_05ms / dev_1ms < 0.6, (dev_05ms, dev_1ms)  # first order in h
    # the error decays as (12) predicts: below 1 mm after 0.15 s (a 4th-order ITAE loop at 50 rad/s)
    assert np.abs((res.y_desired - res.y)[res.t >= 0.15]).max() < 1e-3


def test_ideal_force_error_follows_error_dynamics_13():
    """(13) with lambda_d, lambda_d', lambda_d'' continuous and zero initial force error: lambda = lambda_d
    throughout; the plant follows it to 0.057 N at h = 1 ms and 0.031 N at 0.5 ms (first order in h)."""
    _, _, dev_1ms, res = _deviation_from_error_dynamics(1e-3)
    _, _, dev_05ms, _ = _deviation_from_error_dynamics(5e-4)
    assert dev_1ms < 0.005 * 50.0, dev_1ms
    assert 0.35 < dev_05ms / dev_1ms < 0.65, (dev_05ms, dev_1ms)
    assert np.abs(res.contact_force[:, 0] - res.lambda_desired[:, 0]).max() < 0.25


def _boundary_index(t, tb):
    return int(np.searchsorted(t, tb - 1e-12))


@pytest.mark.parametrize("scenario", ["ideal", "model_error_integral"])
def test_commands_z_gamma_continuous_at_every_segment_boundary(scenario):
    res = run(scenario)
    for series, name in ((res.z, "z"), (res.gamma, "gamma")):
        rate = np.diff(series, axis=0) / H  # rate[k] = (u_{k+2} - u_{k+1}) / h  (row k holds u_{k+1})
        accel = np.diff(rate, axis=0) / H
        for tb in (0.0, *BOUNDARY_TIMES):
            kb = _boundary_index(res.t, tb)
            if kb < 3:
                continue
            lo, hi = kb - 20, kb + 20
            # the value moves by no more than one step of its own rate
            jump = np.abs(series[kb] - series[kb - 1])
            typical_rate = np.abs(rate[lo:hi]).max(axis=0)
            assert np.all(jump <= H * typical_rate * 1.01 + 1e-12), (name, tb, jump, typical_rate)
            # the rate is continuous too: its change at the boundary is no larger than its change nearby
            window = np.r_[lo : kb - 2, kb + 2 : hi]
            typical_accel = np.abs(accel[window]).max(axis=0)
            rate_jump = np.abs(rate[kb - 1] - rate[kb - 2])
            assert np.all(rate_jump <= 3.0 * H * typical_accel + 1e-9), (
                name,
                tb,
                rate_jump,
                H * typical_accel,
            )


def _spike(x: np.ndarray) -> np.ndarray:
    """Per sample j, how far x_j stands out from BOTH neighbours in the same direction (a one-sample spike);
    a step (a jump that stays) scores ~0 because one of its two differences is small."""
    d_back = x[1:-1] - x[:-2]
    d_fwd = x[1:-1] - x[2:]
    same_sign = np.sign(d_back) == np.sign(d_fwd)
    return np.where(same_sign, np.minimum(np.abs(d_back), np.abs(d_fwd)), 0.0)


@pytest.mark.parametrize("scenario", ["ideal", "model_error", "model_error_integral"])
def test_torque_has_no_one_sample_spike_at_segment_boundaries(scenario):
    res = run(scenario)
    spikes = _spike(res.torque)  # row j -> torque row j + 1
    dT = np.abs(np.diff(res.torque, axis=0))
    for tb in BOUNDARY_TIMES:
        kb = _boundary_index(res.t, tb)
        local = spikes[kb - 4 : kb + 4].max(axis=0)
        typical = dT[np.r_[kb - 30 : kb - 5, kb + 5 : kb + 30]].max(axis=0)
        # the literal eq (21) gives spikes of ~50-250 N m here (tens of times the neighbourhood's steps)
        assert np.all(local <= typical + 0.5), (scenario, tb, local, typical)


def test_spike_measure_detects_a_spike_and_ignores_a_step():
    x = np.zeros((20, 1))
    x[10:] = 5.0  # a step
    assert _spike(x).max() == 0.0
    x[5] = 3.0  # a spike
    assert _spike(x).max() == 3.0


def test_functional_iteration_converges_on_the_whole_example():
    res = run("ideal", duration=1.0)
    hist = res.meta["iteration_histogram"]
    print("iterations of eq (29) at h = 1 ms, eps = 1e-10:", hist)
    assert sum(hist.values()) == len(res.t)
    # measured: at most 5 (the paper reports at most 3); each iteration contracts the change by ~1e-3,
    # so 5 are needed when the first correction h theta'' exceeds ~1e-4 rad/s (the initial step: 0.06)
    assert max(hist) <= 5
    assert res.residual.max() < 1e-10


def test_iteration_cap_raises_convergence_error():
    """With a cap of 2 iterations the moving arm cannot reach eps = 1e-10: a clear error, not a bad torque."""
    params = load_params("ideal")
    p = dict(params["flexjoint_controller"], max_iterations=2)
    ctrl = build_controller(p, build_trajectory(params["flexjoint_trajectory"]))
    setup = build_plant(params["flexjoint_plant"])
    state = setup.state0
    ctrl.reset(0.0, state.theta, state.theta_dot, np.zeros(1))
    with pytest.raises(ConvergenceError) as info:
        for k in range(50):
            lam = setup.plant.contact_force(state)
            res = ctrl.step(k, k * H, state.theta, state.theta_dot, state.psi, state.psi_dot, lam)
            state = setup.plant.step(state, res.torque)
    assert info.value.iterations == 2 and info.value.step is not None and info.value.step < 50
    assert "did not converge" in str(info.value)


def test_consistent_force_source_returns_gamma_k():
    """Eq (28) with psi_k from eq (26) gives lambda_k = Gamma_k identically (no force feedback)."""
    res = run("model_error_consistent")
    # row k: lambda_used is lambda_k, gamma is Gamma_{k+1}; so lambda_used[k+1] must equal gamma[k]
    dev = np.abs(res.lambda_used[1:] - res.gamma[:-1]).max()
    assert dev < 1e-6 * 50.0, dev
    # while the plant's real contact force differs (model error): the check is not vacuous
    assert np.abs(res.contact_force - res.lambda_used).max() > 0.5


def test_measured_force_leaves_no_steady_state_error_even_without_integral_terms():
    """A finding that differs from the paper: the generators integrate twice, so a constant acceleration error
    delta (what a 20 % model error leaves at rest) drives the error only through delta'' in
    e(4) + C1 e(3) + ... = -delta'': with the measured force, position and force errors vanish at rest."""
    res = run("model_error", duration=1.0)
    e_final = np.linalg.norm(res.y_desired[-1] - res.y[-1])
    f_final = abs(res.lambda_desired[-1, 0] - res.contact_force[-1, 0])
    assert e_final < 1e-5 and f_final < 1e-2, (e_final, f_final)
    # while the model error is real: the first torque is 20 % above the holding torque
    ideal = run("ideal", duration=1.0)
    assert np.allclose(res.torque[0], 1.2 * ideal.torque[0], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("scenario", ["model_error_consistent", "model_error_integral_consistent"])
def test_consistent_force_source_leaves_a_force_offset_integral_terms_cannot_remove(scenario):
    """With lambda_k = Gamma_k (eq 28 with the consistent psi) eq (23) drives Gamma to lambda_d, not the real
    force; the integral term B3 acts on lambda_d - Gamma as well, so it cannot remove the offset."""
    res = run(scenario, duration=1.0)
    offset = abs(res.contact_force[-1, 0] - res.lambda_desired[-1, 0])
    assert offset > 1.0, offset  # measured: 4.38 N with and without integral terms
    assert abs(res.gamma[-1, 0] - res.lambda_desired[-1, 0]) < 1e-3


@pytest.mark.parametrize(
    "field, kwargs",
    [
        ("h_s", {"h_s": 0.0}),
        ("h_s", {"h_s": -1e-3}),
        ("h_s", {"h_s": float("nan")}),
        ("tolerance", {"tolerance": float("nan")}),
        ("max_iterations", {"max_iterations": 0}),
        ("force_source", {"force_source": "magic"}),
        ("torque_limit_nm", {"torque_limit_nm": (float("nan"),)}),
    ],
)
def test_bad_controller_config_refused_naming_the_field(field, kwargs):
    gains = Gains.itae(np.full(2, 50.0), np.full(1, 600.0), integral=False)
    base = {"h_s": 1e-3, "gains": gains}
    base.update(kwargs)
    with pytest.raises(ConfigError) as info:
        ControllerConfig(**base)
    assert info.value.field == field
    assert field in str(info.value)


def test_nan_gain_refused():
    with pytest.raises(ConfigError) as info:
        Gains.itae(np.array([50.0, float("nan")]), np.full(1, 600.0), integral=False)
    assert "alpha" in str(info.value)


def test_singular_e_p_at_start_pose_refused():
    """Arm stretched (theta3 = 0): J, hence [E; P], is singular (the plane passes through that pose): the
    build refuses the initial pose, and a (re)start at such a state is refused by reset()."""
    params = load_params("ideal", {"flexjoint_controller": {"initial_pose_deg": [-30.0, 30.0, 0.0]}})
    with pytest.raises(ConfigError) as info:
        build_controller(params["flexjoint_controller"], build_trajectory(params["flexjoint_trajectory"]))
    assert info.value.field == "initial_pose_deg" and "a regular pose" in str(info.value)
    params = load_params("ideal")
    ctrl = build_controller(params["flexjoint_controller"], build_trajectory(params["flexjoint_trajectory"]))
    with pytest.raises(ConfigError) as info:
        ctrl.reset(0.0, np.radians([-30.0, 30.0, 0.0]), np.zeros(3), np.zeros(1))
    assert info.value.field == "initial_pose"


def test_initial_pose_off_the_surface_refused():
    with pytest.raises(ConfigError) as info:
        load_and_build = load_params("ideal", {"flexjoint_controller": {"constraint.offset_m": 0.3}})
        build_controller(
            load_and_build["flexjoint_controller"], build_trajectory(load_and_build["flexjoint_trajectory"])
        )
    assert info.value.field == "initial_pose_deg"
    assert "surface" in str(info.value)


@pytest.mark.parametrize(
    "node, name, value",
    [
        ("flexjoint_plant", "h_s", -0.001),
        ("flexjoint_plant", "h_s", 5.0),
        ("flexjoint_plant", "substeps", 0),
        ("flexjoint_controller", "gains.alpha_rad_s", [float("nan")]),
        ("flexjoint_controller", "gains.beta_rad_s", [-600.0]),
        ("flexjoint_controller", "model_error.stiffness_scale", 0.0),
        ("flexjoint_controller", "force_source", "sensor"),
        ("flexjoint_trajectory", "trajectory.t_s", 0.0),
        ("flexjoint_plant", "unknown_parameter", 1.0),
    ],
)
def test_bad_parameter_refused_naming_the_parameter(node, name, value):
    with pytest.raises(ConfigError) as info:
        load_params("ideal", {node: {name: value}})
    assert info.value.field.split("[")[0] == name
