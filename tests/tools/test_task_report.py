"""The report on a scenario with a general task (ur5_table: 6 joints, plane + orientation rows) from a bag:
its targets after the force rise in summary.json, the bag against simulate(), the figures, the report's
section beside a paper scenario's. The bag is written from an in-process run (sim_bag), so it must equal
simulate() bit for bit; a changed sample must be found."""

import json

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from flexjoint_analysis import report  # noqa: E402
from flexjoint_analysis.bag_vs_simulate import QUANTITIES, check, compare  # noqa: E402
from flexjoint_analysis.report_figures import FIGURE_FILES  # noqa: E402
from flexjoint_analysis.run_data import load_run  # noqa: E402
from flexjoint_analysis.sim_bag import simulate_to_bag  # noqa: E402

SCENARIO = "ur5_table"


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    sim = simulate_to_bag(SCENARIO, results)
    simulate_to_bag("ideal", results, duration_s=0.2)  # a paper scenario beside it
    status = report.main(["--results", str(results), "--sampling-study", "skip", "--studies", "skip"])
    return results, sim, status


def test_the_summary_states_the_targets_after_the_force_rise_and_whether_each_is_met(reported):
    results, sim, status = reported
    assert status == 0
    summary = json.loads((results / SCENARIO / "summary.json").read_text())
    targets = summary["targets"]
    assert targets["window_start_s"] == pytest.approx(0.1)  # the force rises over the first 0.1 s
    assert targets["task_rows"] == ["plane", "plane", "orientation", "orientation", "orientation"]
    figures = targets["figures"]
    assert set(figures) == {"position_error_mm", "orientation_error_deg", "force_error_n",
                            "constraint_violation_m", "torque_step_ratio"}
    for f in figures.values():
        assert f["met"] == (f["max"] <= f["limit"])
    assert targets["all_met"] is True
    # the figures are the run's: the force error over the window from the in-process run itself
    window = sim.t >= 0.1 - 1e-12
    force_error = np.abs(sim.lambda_desired - sim.contact_force).max(axis=1)[window].max()
    assert figures["force_error_n"]["max"] == force_error
    assert targets["iterations_29"]["max"] == int(sim.iterations.max())
    assert summary["bag_equals_simulate"] == {"equal": True, "samples": len(sim.t), "differing": {}}


def test_the_figures_and_the_report_section_are_written(reported):
    results, _, _ = reported
    for name in FIGURE_FILES.values():
        assert (results / SCENARIO / name).stat().st_size > 10_000
    text = (results / "report.md").read_text()
    assert "## Scenarios with a general task" in text
    assert "| all targets met | yes |" in text and "| bag == simulate() bit for bit | yes |" in text
    # the paper's sections are the paper scenario's only; the run records list both
    paper, task = text.split("## Scenarios with a general task")
    assert "| quantity | `ideal` |" in paper and SCENARIO not in paper
    assert "| quantity | `ur5_table` |" in task and "`ideal`" in task.split("## Run records")[1]


def test_a_changed_sample_is_found(reported):
    results, _, _ = reported
    run = load_run(results, SCENARIO)
    assert check(run, SCENARIO)["equal"] is True
    run.torque[700, 3] = np.nextafter(run.torque[700, 3], np.inf)  # one ulp
    result = check(run, SCENARIO)
    assert result["equal"] is False and list(result["differing"]) == ["torque"]
    assert result["differing"]["torque"][0] == 700
    assert set(compare(run, run)) == set(QUANTITIES)
