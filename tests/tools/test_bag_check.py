"""bag_check: a bag is complete only with one message per sample on every per-sample topic."""

from __future__ import annotations

import subprocess
import sys

from flexjoint_analysis.sim_bag import simulate_to_bag
from flexjoint_bag.bag_check import bag_problems

PER_SAMPLE = ["/flexjoint/state", "/flexjoint/torque", "/flexjoint/controller_state", "/flexjoint/reference"]


def test_complete_bag_passes_and_short_or_missing_topic_is_named(tmp_path):
    result = simulate_to_bag("ideal", tmp_path / "full", duration_s=0.02)
    samples = len(result.t)
    bag = tmp_path / "full" / "ideal" / "bag"
    assert bag_problems(bag, samples, PER_SAMPLE) == []
    problems = bag_problems(bag, samples + 1, PER_SAMPLE[:1])  # one sample more than recorded
    assert problems == [f"/flexjoint/state: {samples} messages, expected {samples + 1} (one per sample)"]
    # more messages than samples: a problem, unless the topic may carry more (holding commands, others)
    assert bag_problems(bag, samples - 1, ["/flexjoint/torque"]) != []
    assert bag_problems(bag, samples - 1, ["/flexjoint/torque"], may_exceed=["/flexjoint/torque"]) == []
    simulate_to_bag("ideal", tmp_path / "short", duration_s=0.02, topics=PER_SAMPLE[:3])
    short = tmp_path / "short" / "ideal" / "bag"
    assert bag_problems(short, samples, PER_SAMPLE) == [
        f"/flexjoint/reference: 0 messages, expected {samples} (one per sample)"
    ]
    assert bag_problems(short, samples, [], once=["/flexjoint/trajectory"]) == [
        "/flexjoint/trajectory: 0 messages, expected 1"
    ]
    check = [sys.executable, "-m", "flexjoint_bag.bag_check"]
    cli = subprocess.run([*check, str(short), "--samples", str(samples), "--per-sample", *PER_SAMPLE],
                         capture_output=True, text=True)
    assert cli.returncode == 1 and "INCOMPLETE BAG" in cli.stderr and "/flexjoint/reference" in cli.stderr
    ok = subprocess.run([*check, str(bag), "--samples", str(samples), "--per-sample", *PER_SAMPLE],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "complete" in ok.stdout
