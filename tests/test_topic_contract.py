"""One topic contract (DESIGN §4): topic and controller node names are written only in msgs_py/topics.py.

Everywhere else -- the packages, the launch file and the benchmarks -- takes them from there, so renaming a
topic is one edit. The check is on string constants in the code (docstrings and log text may name
topics; an f-string's literal parts are not whole names).
"""

from __future__ import annotations

import ast
from pathlib import Path

from msgs_py import topics

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("gait", "walker_config", "msgs_py", "walker_ros", "nodes", "sim_bridge", "hardware_bridge",
           "trials", "launch", "bench")
CONTRACT = ROOT / "msgs_py" / "topics.py"


def _topic_names() -> set[str]:
    return {v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str) and v.startswith("/")}


def _contract_names() -> set[str]:
    names = _topic_names()
    names |= set(topics.CONTROLLERS) | {"/" + n for n in topics.CONTROLLERS}
    names.add(",".join(topics.COMMAND_SOURCES))
    return names


def literals(source: str) -> list[tuple[int, str]]:
    """(line, value) of the string constants that are a contract name or under /walker/."""
    names = _contract_names()
    return sorted((node.lineno, node.value) for node in ast.walk(ast.parse(source))
                  if isinstance(node, ast.Constant) and isinstance(node.value, str)
                  and (node.value in names or node.value.startswith("/walker/")))


def test_no_topic_or_node_name_literal_outside_the_contract():
    found = []
    for pkg in SCANNED:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path == CONTRACT:
                continue
            found += [f"{path.relative_to(ROOT)}:{line}: {value!r}"
                      for line, value in literals(path.read_text())]
    assert not found, "topic / node names written outside msgs_py/topics.py:\n" + "\n".join(found)


def test_the_check_finds_a_planted_literal():
    source = ('"""Publishes /odom."""\n'
              'pub = node.create_publisher(Odometry, "/odom", qos)\n'
              'sub = node.create_subscription(Bool, "/walker/new_thing", cb, qos)\n'
              'log(f"no sample on {JOINT_STATES}")\n'
              'allow = "kick_controller,swing_generator"\n')
    assert literals(source) == [(2, "/odom"), (3, "/walker/new_thing"),
                                (5, "kick_controller,swing_generator")]


def test_the_contract_gives_every_topic_a_qos():
    assert _topic_names() == set(topics.TOPIC_QOS)
    assert set(topics.TRIAL_OBSERVED) <= set(topics.RECORDED) <= set(topics.TOPIC_QOS)
