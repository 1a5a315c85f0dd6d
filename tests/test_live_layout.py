"""examples/foxglove-therapist-layout.json: a layout file as Foxglove exports and imports it
(configById + a mosaic), each panel's settings named as the SDK's layout schema names them, and
every plotted path a field of a topic the live view and a run's export publish."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

fl = pytest.importorskip("foxglove.layouts")
pytest.importorskip("rosbags")

from exowalk.hardware.loop import LOG_COLUMNS, LOG_NAMES  # noqa: E402
from exowalk.io.ros import LogTopics, typestore  # noqa: E402
from exowalk.joints import JOINTS  # noqa: E402

LAYOUT = Path(__file__).parents[1] / "examples" / "foxglove-therapist-layout.json"
TITLE = "foxglovePanelTitle"  # the app's own key for a panel's title


@pytest.fixture(scope="module")
def layout():
    return json.loads(LAYOUT.read_text())


def leaves(node, panels):
    """The panel ids of a mosaic node, into the layouts of Tab panels."""
    if isinstance(node, str):
        yield node
        for tab in panels[node].get("tabs", []) if node.startswith("Tab!") else []:
            yield from leaves(tab["layout"], panels)
        return
    assert set(node) <= {"direction", "first", "second", "splitPercentage"} and node["direction"] in ("row", "column")
    assert 0 < node.get("splitPercentage", 50) < 100
    yield from leaves(node["first"], panels)
    yield from leaves(node["second"], panels)


def snake(d: dict) -> dict:
    return {re.sub(r"(?<!^)([A-Z])", r"_\1", k).lower(): v for k, v in d.items()}


def sdk_config(kind: str, cfg: dict) -> dict:
    """The panel config rebuilt with the SDK's dataclasses (an unknown key raises TypeError), as JSON."""
    cfg = {k: v for k, v in cfg.items() if k != TITLE}
    if kind == "Plot":
        c = fl.PlotConfig(**snake({**cfg, "paths": [fl.PlotSeries(**snake(p)) for p in cfg["paths"]]}))
        panel = fl.PlotPanel(config=c)
    elif kind == "StateTransitions":
        c = fl.StateTransitionsConfig(**snake({**cfg, "paths": [fl.StateTransitionsSeries(**snake(p))
                                                               for p in cfg["paths"]]}))
        panel = fl.StateTransitionsPanel(config=c)
    elif kind == "Indicator":
        c = fl.IndicatorConfig(**snake({**cfg, "rules": [fl.IndicatorRule(**snake(r)) for r in cfg["rules"]]}))
        panel = fl.IndicatorPanel(config=c)
    else:
        raise AssertionError(f"a panel the test does not know: {kind}")
    return json.loads(panel.to_json())["config"]


def test_the_mosaic_holds_every_panel_once(layout):
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    panels = layout["configById"]
    ids = list(leaves(layout["layout"], panels))
    assert sorted(ids) == sorted(panels) and len(ids) == len(set(ids))
    assert {p.split("!")[0] for p in panels} == {"Tab", "Plot", "Indicator", "StateTransitions"}


def test_each_panels_settings_are_the_sdks_names_and_values(layout):
    for pid, cfg in layout["configById"].items():
        kind = pid.split("!")[0]
        if kind == "Tab":
            assert cfg["activeTabIdx"] == 0 and [t["title"] for t in cfg["tabs"]] == ["Angle vs reference",
                                                                                       "Torque vs limit"]
            continue
        assert sdk_config(kind, cfg) == {k: v for k, v in cfg.items() if k != TITLE}, pid


def paths(layout):
    for pid, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            yield pid, p["value"]
        if "path" in cfg:
            yield pid, cfg["path"]


def test_every_path_is_a_field_the_live_view_publishes(layout):
    """Topic, field and joint index of each path against the live view's topics of a run's log
    (the same rule as the export of that run: exowalk.io.ros.LogTopics)."""
    topics = LogTopics(LOG_COLUMNS, LOG_NAMES, stamp="wall_time", limits=[60.0] * len(JOINTS)).topics
    T = typestore().types
    plotted = set()
    for pid, path in paths(layout):
        m = re.fullmatch(r"(/[\w/]+)\.(\w+)(?:\[(\d+)\])?", path)
        assert m, path
        topic, fld, i = m.group(1), m.group(2), m.group(3)
        assert topic in topics, path
        assert fld in T[topics[topic]].__dataclass_fields__, path
        if i is not None:  # a joint: the one the panel names
            assert pid.endswith("_" + JOINTS[int(i)]), (pid, path)
        plotted.add(path)
    for i, j in enumerate(JOINTS):  # what a therapist asked for, per joint
        assert {f"/joint_states.position[{i}]", f"/joint_reference.position[{i}]", f"/joint_states.effort[{i}]",
                f"/exowalk/torque_limit.upper[{i}]", f"/exowalk/torque_limit.lower[{i}]"} <= plotted, j
    assert {"/exowalk/phase.data", "/exowalk/safety.data", "/exowalk/trip.data", "/exowalk/command.data"} <= plotted
    rules = {r["rawValue"] for c in layout["configById"].values() for r in c.get("rules", [])}
    assert {"estop", "none"} | set(LOG_NAMES["safety"]) <= rules  # the e-stop and every safety state shown
