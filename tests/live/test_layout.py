"""foxglove/flexjoint.json (the app's import format) and flexjoint.sdk.json: the committed layouts are the
ones flexjoint_live.layout builds, and every plotted message path names a forwarded topic and a field of its
message type (or the layout's user script output)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from flexjoint_live.layout import (
    CLASSIC_SCRIPT_PREFIX,
    ERRORS_SCRIPT,
    ERRORS_SCRIPT_TOPIC,
    FILES,
    PLOTS,
    layout_json,
)
from flexjoint_live.live_node import SCENE_TOPIC
from flexjoint_live.project import FORWARDED_TOPICS
from flexjoint_msgs.msg import ControllerState

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / "foxglove" / "flexjoint.sdk.json"
CLASSIC = ROOT / "foxglove" / "flexjoint.json"
PATH_RE = re.compile(r"(/[\w/]+)\.(\w+)\[(\d+)\]")


def _panels(node: dict):
    if node.get("type") == "panel":
        yield node
    for item in node.get("items", []) + node.get("tabs", []):
        yield from _panels(item["content"])


def test_committed_layouts_are_the_generated_ones():
    for name, kind in FILES.items():
        text = (ROOT / "foxglove" / name).read_text()
        assert text == layout_json(kind), f"{name} out of date: python -m flexjoint_live.layout foxglove"


def _leaves(tree):
    if isinstance(tree, str):
        yield tree
    else:
        assert tree["direction"] in ("row", "column") and 0 < tree["splitPercentage"] < 100
        yield from _leaves(tree["first"])
        yield from _leaves(tree["second"])


def test_classic_layout_holds_the_same_panels_and_paths():
    classic = json.loads(CLASSIC.read_text())
    leaves = list(_leaves(classic["layout"]))
    assert sorted(leaves) == sorted(classic["configById"])  # every panel placed once
    assert sorted(k.split("!")[0] for k in leaves) == ["3D", "DiagnosticSummary"] + ["Plot"] * len(PLOTS)
    plots = [c for k, c in classic["configById"].items() if k.startswith("Plot!")]
    plotted = [series["value"] for config in plots for series in config["paths"]]
    expected = [path.replace("/foxglove_script/", CLASSIC_SCRIPT_PREFIX)
                for series in PLOTS.values() for path, *_ in series]
    assert plotted == expected
    (script,) = classic["userNodes"].values()
    assert f'output = "{CLASSIC_SCRIPT_PREFIX}flexjoint_errors"' in script["sourceCode"]
    three_dee = next(c for k, c in classic["configById"].items() if k.startswith("3D!"))
    assert three_dee["topics"][SCENE_TOPIC]["visible"] is True


def test_layout_has_the_papers_plots_the_3d_panel_and_the_diagnostics():
    layout = json.loads(LAYOUT.read_text())
    kinds = [p["panelType"] for p in _panels(layout["content"])]
    assert kinds.count("Plot") == len(PLOTS) == 4
    three_dee = next(p for p in _panels(layout["content"]) if p["panelType"] == "ThreeDee")
    assert three_dee["config"]["topics"][SCENE_TOPIC]["visible"] is True
    diagnostics = next(p for p in _panels(layout["content"]) if p["panelType"] == "DiagnosticsSummary")
    assert diagnostics["config"]["topicToRender"] == "/diagnostics"
    titles = " ".join(PLOTS)
    for figure in range(2, 10):
        assert str(figure) in titles, f"Fig. {figure} has no plot"


def test_every_plotted_path_is_a_field_of_a_forwarded_topic():
    types = dict(FORWARDED_TOPICS)
    for series in PLOTS.values():
        for path, _label, _style, _color in series:
            topic, field, _index = PATH_RE.fullmatch(path).groups()
            if topic == ERRORS_SCRIPT_TOPIC:
                assert f"{field}:" in ERRORS_SCRIPT
                continue
            assert topic in types, f"{path}: {topic} is not forwarded (nor recorded)"
            assert field in types[topic].get_fields_and_field_types(), f"{path}: no field {field}"


def test_error_script_reads_fields_of_controller_state():
    assert 'inputs = ["/flexjoint/controller_state"]' in ERRORS_SCRIPT
    fields = ControllerState.get_fields_and_field_types()
    for name in re.findall(r"\bm\.(\w+)", ERRORS_SCRIPT):
        assert name in fields, name
