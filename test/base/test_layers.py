
"""The rooms of the package and the floors they stand on: every import goes to its own room or one below.

The floors, bottom first (the README's architecture diagram is this list):

    base        contract, errors, schema, kept, settings, yaml_input, paths
    model       the physics of the vertical model
    analysis    signal processing and the monitor (numpy/scipy)
    sim         the simulation engine over the model
    studies     parameter studies, the suspension advisor, the reproduction report
    validation  the monitor judged on data of known truth (the benchmarks' figures)
    wire        message codecs, QoS, the diagnostics codecs (no rclpy)
    bag         rosbag2 MCAP storage: read, write, scan, recover, rosbag2's rules
    plots       the figures (matplotlib)
    offline     applications on bags: analyze, dataset, calibration, synchronous demodulation
    onboard     the car's event archive
    live        the live view (foxglove-sdk's WebSocket server)
    fleet       the depot: Dask, Parquet, DuckDB
    nodes       the ROS 2 nodes (rclpy)
    sim_node    the simulator node
    demo        the main job
    cli         the carbody-monitor command

No module imports a room above its own (lazy, function-level imports count too), and the imports form
no cycle; the core imports without rclpy.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from testpaths import ROOT

BASE = ("contract", "errors", "schema", "kept", "settings", "yaml_input", "paths")
ROOMS = (
    "base", "model", "analysis", "sim", "studies", "validation", "wire", "bag", "plots", "offline", "onboard",
    "live", "fleet", "nodes", "sim_node", "demo", "cli",
)


def room_of(module: str) -> str:
    """The room a module (``carbody_monitor.x.y`` or ``sim_node.z``) stands in."""
    parts = module.split(".")
    if parts[0] == "sim_node":
        return "sim_node"
    if len(parts) == 1 or parts[1] in BASE:
        return "base"
    assert parts[1] in ROOMS, f"{module}: in no room of the layer table (add it to test_layers.ROOMS)"
    return parts[1]


def _modules() -> dict[str, Path]:
    out = {}
    for path in [*(ROOT / "carbody_monitor").rglob("*.py"), *(ROOT / "sim_node").rglob("*.py")]:
        rel = path.relative_to(ROOT).with_suffix("")
        out[".".join(p for p in rel.parts if p not in ("__init__", "__main__"))] = path
    return out


def module_imports() -> dict[str, set[str]]:
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):  # lazy (function-level) imports count too
            if isinstance(node, ast.ImportFrom) and node.module:
                # from package import submodule: the submodule is what is imported
                subs = {f"{node.module}.{a.name}" for a in node.names} & set(modules)
                deps.update(subs or {node.module})
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d.startswith(("carbody_monitor", "sim_node")) and d != name}
    return graph


def test_every_import_goes_to_its_own_room_or_below():
    floor = {r: i for i, r in enumerate(ROOMS)}
    back = []
    for mod, deps in module_imports().items():
        for d in deps:
            if floor[room_of(d)] > floor[room_of(mod)]:
                back.append(f"{mod} ({room_of(mod)}) imports {d} ({room_of(d)})")
    assert not back, "\n".join(sorted(back))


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


def test_the_readme_diagram_is_this_table():
    readme = (ROOT / "README.md").read_text()
    block = readme.split("<!-- rooms:begin -->", 1)[1].split("<!-- rooms:end -->", 1)[0]
    listed = [line.split()[0].rstrip("/") for line in block.splitlines() if line.strip() and not line.startswith("`")]
    assert listed == list(ROOMS), listed


def test_core_and_bag_import_without_rclpy():
    code = (
        "import sys\n"
        "import carbody_monitor.studies.parameter_studies, carbody_monitor.model.synthesis, carbody_monitor.cli\n"
        "import carbody_monitor.analysis.monitor, carbody_monitor.offline.analyze, carbody_monitor.offline.dataset\n"
        "import carbody_monitor.sim.engine, carbody_monitor.contract, carbody_monitor.wire.diagnostics\n"
        "import carbody_monitor.nodes.params, carbody_monitor.fleet.store\n"
        "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rosidl'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
