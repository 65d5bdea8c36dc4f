"""The layers go one way and no module imports itself round a circle.

``contract``, ``diagnostics``, ``model``, ``analysis`` and ``sim`` (numpy/scipy) never import the bag
layer or the ROS glue; ``bag`` never imports the ROS glue; the imports of the package (lazy ones too)
form no cycle.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = (
    "carbody_monitor.contract",
    "carbody_monitor.wire.diagnostics",
    "carbody_monitor.model",
    "carbody_monitor.analysis",
    "carbody_monitor.sim",
)
GLUE = ("carbody_monitor.nodes", "carbody_monitor.demo", "carbody_monitor.cli", "sim_node")


def module_imports() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for path in [*(ROOT / "carbody_monitor").rglob("*.py"), *(ROOT / "sim_node").rglob("*.py")]:
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(p for p in rel.parts if p != "__init__")
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):  # lazy (function-level) imports count too
            if isinstance(node, ast.ImportFrom) and node.module:
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d.startswith(("carbody_monitor", "sim_node"))}
    return graph


def test_core_imports_neither_bag_nor_ros_glue():
    for mod, deps in module_imports().items():
        if mod.startswith(CORE):
            assert not {d for d in deps if d.startswith(("carbody_monitor.bag", *GLUE))}, mod
        if mod.startswith("carbody_monitor.bag"):
            assert not {d for d in deps if d.startswith(GLUE)}, mod


def test_no_import_cycle():
    graph = module_imports()
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            d = d if d in graph else next((g for g in graph if d.startswith(g + ".")), d)
            if state.get(d) == 1:
                raise AssertionError(" -> ".join([*path, m, d]))
            if d in graph and not state.get(d):
                visit(d, [*path, m])
        state[m] = 2

    for m in graph:
        if not state.get(m):
            visit(m, [])


def test_core_and_bag_import_without_rclpy():
    code = (
        "import sys\n"
        "import carbody_monitor.studies.parameter_studies, carbody_monitor.model.synthesis, carbody_monitor.cli\n"
        "import carbody_monitor.analysis.monitor, carbody_monitor.offline.analyze, carbody_monitor.offline.dataset\n"
        "import carbody_monitor.sim.engine, carbody_monitor.contract, carbody_monitor.wire.diagnostics\n"
        "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rosidl'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
