"""The Foxglove layout of the project, made with the SDK's layout API, in two files:

    python -m flexjoint_live.layout foxglove

- foxglove/flexjoint.json: the layout file the Foxglove app (and Lichtblick, Foxglove Studio) exports and
  imports (Layout > Import from file): `configById` panel configs, a `layout` split tree, `userNodes`;
  converted from the SDK's layout tree (`classic_layout`);
- foxglove/flexjoint.sdk.json: the same layout as the SDK serializes it (`Layout.to_json`, version 1), for
  the SDK's own uses of layouts.

Panels: the paper's figures as plots (Figs 2, 4, 7: y and y^d; Figs 3, 5, 8: the contact force and lambda^d;
Figs 6, 9: the torques T), the tracking errors (a user script: y^d - y and lambda^d - lambda_used from
/flexjoint/controller_state), the 3D panel of /flexjoint/scene and the diagnostics. Every series is a message
path of a topic both the live view and the recorded bags carry, with the same name and type, and uses the
message's receive time (the log time in a bag), so the layout works for both.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

__all__ = ["PLOTS", "ERRORS_SCRIPT_TOPIC", "ERRORS_SCRIPT", "build_layout", "main"]

SCENE_TOPIC = "/flexjoint/scene"
ERRORS_SCRIPT_TOPIC = "/foxglove_script/flexjoint_errors"
CLASSIC_SCRIPT_PREFIX = "/studio_script/"  # user script outputs in the app's exported layouts
CLASSIC_PANEL_TYPES = {"Plot": "Plot", "ThreeDee": "3D", "DiagnosticsSummary": "DiagnosticSummary"}
FILES = {"flexjoint.json": "classic", "flexjoint.sdk.json": "sdk"}

# title -> [(message path, label, line style, colour index)]: a response and its desired value share a colour
PLOTS: dict[str, list[tuple[str, str, str, int]]] = {
    "Figs 2, 4, 7: end point position y and desired y^d [m]": [
        ("/flexjoint/controller_state.y[0]", "y1", "solid", 0),
        ("/flexjoint/controller_state.y_desired[0]", "y1 desired", "dashed", 0),
        ("/flexjoint/controller_state.y[1]", "y2", "solid", 1),
        ("/flexjoint/controller_state.y_desired[1]", "y2 desired", "dashed", 1),
    ],
    "Figs 3, 5, 8: contact force lambda and desired lambda^d [N]": [
        ("/flexjoint/state.contact_force[0]", "lambda (plant)", "solid", 0),
        ("/flexjoint/reference.lambda_desired[0]", "lambda desired", "dashed", 3),
        ("/flexjoint/controller_state.lambda_used[0]", "lambda fed back (eq 23)", "dotted", 1),
    ],
    "Figs 6, 9: joint torques T [N m]": [
        ("/flexjoint/torque.torque[0]", "T1", "solid", 0),
        ("/flexjoint/torque.torque[1]", "T2", "solid", 1),
        ("/flexjoint/torque.torque[2]", "T3", "solid", 2),
    ],
    "Tracking errors y^d - y [m] and lambda^d - lambda_used [N]": [
        (f"{ERRORS_SCRIPT_TOPIC}.position_error_m[0]", "y1 desired - y1 [m]", "solid", 0),
        (f"{ERRORS_SCRIPT_TOPIC}.position_error_m[1]", "y2 desired - y2 [m]", "solid", 1),
        (f"{ERRORS_SCRIPT_TOPIC}.force_error_n[0]", "lambda desired - lambda used [N]", "dashed", 3),
    ],
}
_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")

ERRORS_SCRIPT = f"""\
// Tracking errors of the controller, per sample: y^d - y [m] and lambda^d - lambda_used [N].
import {{ Input }} from "./types.ts";

type Output = {{
  step: number;
  position_error_m: number[];
  force_error_n: number[];
}};

export const inputs = ["/flexjoint/controller_state"];
export const output = "{ERRORS_SCRIPT_TOPIC}";

export default function script(event: Input<"/flexjoint/controller_state">): Output {{
  const m = event.message;
  const y = Array.from(m.y), yd = Array.from(m.y_desired);
  const lam = Array.from(m.lambda_used), lamd = Array.from(m.lambda_desired);
  return {{
    step: Number(m.step),
    position_error_m: yd.map((v, i) => v - y[i]),
    force_error_n: lamd.map((v, i) => v - lam[i]),
  }};
}}
"""


def _plot(title: str, series: list[tuple[str, str, str, int]]) -> fl.PlotPanel:
    # enabled and the receive time (a bag's log time) explicit: older app versions read them from the file
    paths = [fl.PlotSeries(value=path, label=label, line_style=style, color=_COLORS[color], enabled=True,
                           timestamp_method="receiveTime")
             for path, label, style, color in series]
    config = fl.PlotConfig(paths=paths, show_legend=True, legend_display="top", x_axis_val="timestamp")
    return fl.PlotPanel(title=title, config=config)


def _three_dee() -> fl.ThreeDeePanel:
    return fl.ThreeDeePanel(
        title="3D: links (Pinocchio FK of theta), surface, contact force, desired path",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            topics={SCENE_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            camera_state=fl.ThreeDeeCameraState(perspective=True, distance=3.0, phi=60.0, theta_offset=45.0,
                                                target=(0.3, 0.5, 0.0)),
        ),
    )


def build_layout() -> fl.Layout:
    plots = [_plot(title, series) for title, series in PLOTS.items()]
    grid = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(content=fl.SplitContainer(direction="row", items=[fl.SplitItem(content=plots[0]),
                                                                       fl.SplitItem(content=plots[1])])),
        fl.SplitItem(content=fl.SplitContainer(direction="row", items=[fl.SplitItem(content=plots[2]),
                                                                       fl.SplitItem(content=plots[3])])),
    ])
    side = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=2, content=_three_dee()),
        fl.SplitItem(proportion=1, content=fl.DiagnosticsSummaryPanel(
            title="Diagnostics", config=fl.DiagnosticsSummaryConfig(topic_to_render="/diagnostics"))),
    ])
    content = fl.SplitContainer(direction="row", items=[fl.SplitItem(proportion=1, content=side),
                                                        fl.SplitItem(proportion=2, content=grid)])
    return fl.Layout(content=content,
                     user_scripts={"flexjoint_errors": fl.UserScript(name="flexjoint errors",
                                                                     source_code=ERRORS_SCRIPT)})


def classic_layout(sdk: dict) -> dict:
    """The SDK's layout (a `Layout.to_json` dict) in the app's export format: each panel's config under
    `<type>!<id>` in `configById` (its title as `foxglovePanelTitle`), splits as a binary `layout` tree
    (first, second, direction, splitPercentage), user scripts as `userNodes` (outputs /studio_script/...)."""
    config_by_id: dict[str, dict] = {}

    def node(content: dict):
        if content["type"] == "panel":
            kind = CLASSIC_PANEL_TYPES[content["panelType"]]
            panel_id = f"{kind}!flexjoint{len(config_by_id)}"
            config = dict(content.get("config") or {})
            if content.get("title"):
                config["foxglovePanelTitle"] = content["title"]
            config_by_id[panel_id] = config
            return panel_id
        if content["type"] != "split":
            raise ValueError(f"no classic form for a {content['type']} container")
        return split(content["items"], content["direction"])

    def split(items: list[dict], direction: str):
        if len(items) == 1:
            return node(items[0]["content"])
        total = sum(item.get("proportion", 1) for item in items)
        first = node(items[0]["content"])
        return {"first": first, "second": split(items[1:], direction), "direction": direction,
                "splitPercentage": round(100.0 * items[0].get("proportion", 1) / total, 3)}

    tree = node(sdk["content"])
    user_nodes = {key: {"name": script["name"], "sourceCode": script["sourceCode"]}
                  for key, script in (sdk.get("userScripts") or {}).items()}
    classic = {"configById": config_by_id, "globalVariables": sdk.get("variables") or {},
               "userNodes": user_nodes, "playbackConfig": {"speed": 1.0}, "layout": tree}
    return json.loads(json.dumps(classic).replace("/foxglove_script/", CLASSIC_SCRIPT_PREFIX))


def layout_json(kind: str = "classic") -> str:
    """A committed layout file's text (indented JSON, a final newline): kind "classic" or "sdk"."""
    sdk = json.loads(build_layout().to_json())
    return json.dumps(classic_layout(sdk) if kind == "classic" else sdk, indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    folder = Path((argv if argv is not None else sys.argv[1:] or ["foxglove"])[0])
    folder.mkdir(parents=True, exist_ok=True)
    for name, kind in FILES.items():
        (folder / name).write_text(layout_json(kind), encoding="utf-8")
        print(f"layout: {folder / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
