"""viz/foxglove_layout.json and viz/plotjuggler_layout.xml (issue 18 item 6): every series they plot is a
field of the topic's message -- the typed names of walker_interfaces -- and the panels exist."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from visualization_msgs.msg import MarkerArray

from msgs_py.topics import DIAGNOSTICS, ENERGY, MARKERS, PHASE, STEPS
from msgs_py.typed import TOPICS, message_class
from walker_ros.lockstep import CommandGate
from walker_ros.node import WalkerNode

VIZ = Path(__file__).resolve().parents[1] / "viz"
TYPES = {**{topic: message_class(cls) for topic, cls in TOPICS.items()}, MARKERS: MarkerArray,
         DIAGNOSTICS: DiagnosticArray}
#: what each layout must show (issue 18 item 6)
WANTED = {STEPS: {"midstance_speed_mps", "target_speed_mps"}, ENERGY: {"energy_j", "target_energy_j",
                                                                       "kick_rate_mps"},
          PHASE: {"phase"}}


def _field(topic: str, field: str) -> None:
    """Assert ``field`` is a (numeric) field of ``topic``'s message."""
    fields = TYPES[topic].get_fields_and_field_types()
    assert field in fields, f"{topic} has no field {field!r}: {sorted(fields)}"
    assert fields[field] in ("double", "uint8", "uint32", "boolean"), (topic, field, fields[field])


def _split(path: str, sep: str) -> tuple[str, str]:
    topic = max((t for t in TYPES if path.startswith(t + sep)), key=len, default=None)
    assert topic is not None, f"{path}: not a walker topic"
    return topic, path[len(topic) + 1:]


def _diagnostic_keys() -> set[str]:
    gate = CommandGate(period_ns=1_000_000, sources=("a",), observers=("o",))
    return set(gate.values())


def test_the_foxglove_layout_plots_typed_fields():
    layout = json.loads((VIZ / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    kinds = {pid.split("!")[0] for pid in panels}
    assert {"3D", "Plot", "StateTransitions", "DiagnosticStatusPanel"} <= kinds
    assert panels["3D!walker"]["topics"] == {MARKERS: {"visible": True}}
    plotted: dict[str, set[str]] = {}
    for cfg in panels.values():
        paths = [p["value"] for p in cfg.get("paths", [])]
        if "xAxisPath" in cfg:
            paths.append(cfg["xAxisPath"]["value"])
        for path in paths:
            topic, field = _split(path, ".")
            _field(topic, field)
            plotted.setdefault(topic, set()).add(field)
    for topic, fields in WANTED.items():
        assert fields <= plotted.get(topic, set()), topic
    diag = panels["DiagnosticStatusPanel!latency"]
    assert diag["topicToRender"] == DIAGNOSTICS and diag["selectedHardwareId"] == WalkerNode.HARDWARE_ID
    assert diag["selectedName"] == "/sim_bridge"

    def ids(node):  # every panel the layout tree places
        return {node} if isinstance(node, str) else ids(node["first"]) | ids(node["second"])

    assert ids(layout["layout"]) == set(panels)


def test_the_plotjuggler_layout_plots_typed_fields():
    root = ET.parse(VIZ / "plotjuggler_layout.xml").getroot()
    curves = [c.get("name") for c in root.iter("curve")]
    assert curves
    plotted: dict[str, set[str]] = {}
    keys = _diagnostic_keys()
    for name in curves:
        topic, field = _split(name, "/")
        if topic == DIAGNOSTICS:  # PlotJuggler's diagnostics parser: /<hardware_id>/<status name>/<key>
            prefix = f"{WalkerNode.HARDWARE_ID}//sim_bridge/"
            assert field.startswith(prefix) and field[len(prefix):] in keys, name
            continue
        _field(topic, field)
        plotted.setdefault(topic, set()).add(field)
    for topic, fields in WANTED.items():
        assert fields <= plotted.get(topic, set()), topic


@pytest.mark.parametrize("name", ["foxglove_layout.json", "plotjuggler_layout.xml"])
def test_the_layouts_are_installed_with_the_package(name):
    import viz

    assert (Path(viz.__file__).parent / name).is_file()
