"""The report's MuJoCo section from bags of in-process runs of the paper's ideal and model_error scenarios on
both plants (the whole 1 s: the release after t = 0.6 s is part of what it explains)."""

import dataclasses
import math
import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from flexjoint_analysis import report  # noqa: E402
from flexjoint_analysis.report_mujoco import FIGURE_FILE, compare_pair, signed_gap_m  # noqa: E402
from flexjoint_analysis.run_data import load_run  # noqa: E402
from flexjoint_analysis.sim_bag import simulate_to_bag  # noqa: E402
from flexjoint_core.simulation import load_params  # noqa: E402

SCENARIOS = ("ideal", "mujoco_ideal", "model_error", "mujoco_model_error")


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    sims = {s: simulate_to_bag(s, results) for s in SCENARIOS}
    status = report.main(["--results", str(results), "--sampling-study", "skip", "--studies", "skip"])
    return results, sims, status, (results / "report.md").read_text()


def _section(text: str) -> str:
    start = text.index("## The paper's example on MuJoCo")
    return text[start:text.index("\n## ", start + 1)]


def test_the_report_has_the_section_and_its_figure(reported):
    results, _, status, text = reported
    assert status == 0
    section = _section(text)
    assert "`mujoco_ideal` beside `ideal`, `mujoco_model_error` beside `model_error`" in section
    assert f"]({FIGURE_FILE})" in section and (results / FIGURE_FILE).stat().st_size > 10_000
    assert "| plant (engine) | `eq30`" not in text  # the row shows the engine per scenario
    assert re.search(r"\| plant \(engine\) \| eq30 \| eq30 \| mujoco \| mujoco \|", text)


def test_the_pair_numbers_are_those_of_the_runs_and_their_properties(reported):
    results, sims, _, text = reported
    section = _section(text)
    for base, pull in (("ideal", True), ("model_error", False)):
        name = f"mujoco_{base}"
        params = load_params(name)
        bags = compare_pair(load_run(results, base), load_run(results, name), params, name)
        runs = compare_pair(sims[base], sims[name], params, name)
        # from the bags what the in-process runs give: exactly, but for the times (stamps k h, rounded to ns)
        for field, value in dataclasses.asdict(runs).items():
            if field.endswith("_s"):
                np.testing.assert_allclose(getattr(bags, field), value, rtol=1e-12, err_msg=field)
            else:
                np.testing.assert_equal(getattr(bags, field), value, err_msg=field)
        p = bags
        assert p.open_in_contact == 0  # contact held while lambda^d > 0
        assert 0.5e-6 < p.penetration_m < 10e-6  # compliant: micrometres under 50 N
        assert 1e7 < p.plateau_force_n / p.plateau_penetration_m < 1e8
        assert p.d_lambda_n < 0.05 and p.d_torque_nm < 2.0  # docs/mujoco.md's agreement, twice as loose
        assert p.eq_gap_after_m < 1e-9  # eq 30: bilateral, the end point stays on the plane
        assert p.d_y_after_m < 1e-4
        if pull:  # eq 30 pulls after the release: MuJoCo's contact opens and the end point leaves
            assert p.eq_lambda_after[0] < 0.0
            assert p.mj_open_after > 0.9 * p.after_samples and p.mj_lift_m > 1e-3
            assert f"is open at {p.mj_open_after} of the {p.after_samples} samples" in section
        else:  # the controller keeps pressing: the contact stays closed
            assert p.eq_lambda_after[0] > 0.0 and p.mj_open_after == 0 and math.isnan(p.mj_first_open_s)
            assert f"({p.mj_open_after} of the {p.after_samples} samples with λ = 0" in section


def test_the_gap_is_the_mujoco_plants_own(reported):
    """g from the recorded theta with the core's kinematics equals MuJoCo's sphere centre against the plane
    (MujocoPlant.gap_m) at the same state."""
    from flexjoint_core.plant import PlantState
    from flexjoint_core.simulation import build_scenario

    _, sims, _, _ = reported
    run = sims["mujoco_ideal"]
    loop = build_scenario("mujoco_ideal")
    gap = signed_gap_m(run, loop.params)
    for k in (0, 100, 300, 700, 1000):
        s = PlantState(run.theta[k], run.theta_dot[k], run.psi[k], run.psi_dot[k], float(run.t[k]), k)
        loop.plant.reset(s)
        assert abs(loop.plant.gap_m() - gap[k]) < 1e-12


def test_the_friction_table_reports_which_settings_hold(reported):
    """docs/mujoco.md: only a slow friction time constant (0.1 s, elliptic cone) at mu = 0.1 holds; the
    pyramidal cone fails within 0.1 s."""
    _, _, _, text = reported
    rows = {line.split(" | ")[0].lstrip("| "): line for line in _section(text).splitlines()
            if line.startswith("| mu ")}
    assert len(rows) == 5
    assert "| holds |" in rows["mu 0.1, elliptic cone, friction time constant 0.1 s"]
    pyramidal = re.search(r"at t = ([\d.e-]+) s", rows["mu 0.1, pyramidal cone"])
    assert pyramidal and float(pyramidal.group(1)) < 0.1
