"""The package's import graph: no cycle, and every edge goes down the layers (DESIGN §3, issue 17).

Bottom to top:

1. ``gait/`` (the ROS-free core), ``walker_config/`` (the parameter specs and data lookup) and ``msgs_py/``
   (the contracts);
2. ``walker_ros/``, the shared ROS plumbing;
   they may import each other, without a cycle;
3. ``nodes/`` (the controllers), ``viz/`` (the markers), ``sim_bridge/`` and
   ``hardware_bridge/``: none of them imports another,
   except that the hardware bridge's emulated mode runs the plant through the simulator's ROS-free API
   (``sim_bridge.sim``, and ``sim_bridge.boom`` for the radial boom's parameters);
4. ``trials/``, which runs all of them.

Every ``import`` counts, also those inside functions: a lazy import is an edge too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"gait": 1, "walker_config": 1, "msgs_py": 1, "walker_ros": 2,
          "nodes": 3, "viz": 3, "sim_bridge": 3, "hardware_bridge": 3, "trials": 4}
#: the edges allowed inside a layer between packages: (importer package, imported module) -- the emulated
#: robot's plant (hardware_bridge.emulator.emulated_plant), both ROS-free
SIDEWAYS = {("hardware_bridge", "sim_bridge.sim"), ("hardware_bridge", "sim_bridge.boom")}
#: what gait/ stays free of (DESIGN §3)
GAIT_FREE_OF = {"rclpy", "mujoco", "can", "cantools", "rosidl_runtime_py", "walker_ros", "msgs_py"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, module: str) -> set[str]:
    """Absolute names of everything ``path`` imports (relative imports resolved)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module
            out.add(stem)
            out.update(f"{stem}.{alias.name}" for alias in node.names)  # a submodule or a name in stem
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for pkg in LAYERS for p in (ROOT / pkg).rglob("*.py")}
    edges = {}
    for module, path in files.items():
        # keep the imports of our own modules; "from a.b import name" counts as an edge to a.b (or to
        # a.b.name when that is a module)
        edges[module] = {name for name in _imports(path, module) if name in files and name != module}
    return edges


def _top(module: str) -> str:
    return module.split(".")[0]


def test_every_package_is_layered(graph):
    assert {_top(m) for m in graph} == set(LAYERS)


def upward_edges(graph: dict[str, set[str]]) -> list[str]:
    """The edges that go up the layers or sideways between packages (other than SIDEWAYS)."""
    bad = []
    for module, targets in graph.items():
        for target in targets:
            src, dst = _top(module), _top(target)
            down = LAYERS[dst] < LAYERS[src] or LAYERS[dst] == LAYERS[src] == 1  # the bottom layer: no cycle
            if src != dst and not down and (src, target) not in SIDEWAYS:
                bad.append(f"{module} -> {target} (layer {LAYERS[src]} -> {LAYERS[dst]})")
    return sorted(bad)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one module: the import cycles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_imports_go_down_the_layers(graph):
    bad = upward_edges(graph)
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def test_no_import_cycle(graph):
    assert not cycles(graph)


def test_gait_is_free_of_ros_mujoco_can():
    external = set()
    for path in (ROOT / "gait").rglob("*.py"):
        external |= {_top(name) for name in _imports(path, _module_name(path))}
    assert not external & GAIT_FREE_OF


def test_the_checks_see_a_planted_cycle_and_upward_edges(tmp_path):
    """The checks are not blind: a planted cycle, an upward and a sideways edge are all found, and the
    import parser resolves relative imports."""
    planted = {"gait.x": {"gait.y", "trials.cli"}, "gait.y": {"gait.x"}, "trials.cli": {"gait.x"},
               "nodes.a": {"sim_bridge.bridge_node"}, "hardware_bridge.b": {"sim_bridge.sim"},
               "sim_bridge.bridge_node": set(), "sim_bridge.sim": set()}
    assert cycles(planted) == [["gait.x", "gait.y", "trials.cli"]]
    assert upward_edges(planted) == ["gait.x -> trials.cli (layer 1 -> 4)",
                                     "nodes.a -> sim_bridge.bridge_node (layer 3 -> 3)"]
    (tmp_path / "gait").mkdir()
    (tmp_path / "gait" / "y.py").write_text("from . import x\nfrom .x import f\nimport numpy\n")
    assert _imports(tmp_path / "gait" / "y.py", "gait.y") == {"gait", "gait.x", "gait.x.f", "numpy"}
