"""The nodes' parameter files and the README's parameter tables, made from the parameter dataclasses.

Every setting is declared once, as a field of a parameter dataclass (unit, range, description, live);
``config/<node>.yaml`` and the README's tables are *made* from those declarations
(``make params`` writes them, ``test/nodes/test_param_files.py`` fails when they differ), so the defaults
cannot drift between the code, the files and the documentation.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from carbody_monitor.analysis.params import AnalysisParams
from carbody_monitor.nodes.params import PlayerParams, RecorderParams
from carbody_monitor.schema import range_text
from carbody_monitor.sim.params import SimParams

#: node -> (parameter class, config file, what the file is for)
NODES: dict[str, tuple[type, str, str]] = {
    "analysis_node": (AnalysisParams, "analysis.yaml", "the analysis node (also read by `carbody-monitor analyze`)"),
    "sim_node": (SimParams, "sim.yaml", "the simulator node"),
    "recorder_node": (RecorderParams, "recorder.yaml", "the recorder node"),
    "player_node": (PlayerParams, "player.yaml", "the player node"),
}
CONFIG = Path(__file__).resolve().parents[2] / "config"


def _value(v: Any) -> str:
    """A default as YAML text (flow style for lists, quoted empty strings)."""
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):  # a float every YAML reader takes as one (YAML 1.1 wants the dot: 1.0e-06)
        text = repr(v)
        mantissa, e, exponent = text.partition("e")
        return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text
    if isinstance(v, str):
        return json.dumps(v) if v == "" or any(c in v for c in ":#{}[],&*!|>'\"%@`") or v.strip() != v else v
    return "null" if v is None else str(v)


def _comment(f: dataclasses.Field[Any]) -> str:
    meta = f.metadata
    unit = f" [{meta['unit']}]" if meta.get("unit") and meta["unit"] != "-" else ""
    rng = range_text(meta)
    allowed = f" (allowed: {rng})" if rng != "any" else ""
    live = ", live" if meta.get("live") else ""
    return f"{meta.get('doc', '')}{unit}{allowed}{live}"


def param_file(node: str) -> str:
    """The text of ``config/<node>.yaml``: every field of the node's parameter class, with its description."""
    cls, name, what = NODES[node]
    lines = [
        f"# Parameters of {what}: `--ros-args --params-file config/{name}`.",
        f"# \"/**/{node}\" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).",
        "# Made from the parameter declarations (carbody_monitor.nodes.param_files, `make params`): edit those.",
        f"/**/{node}:",
        "  ros__parameters:",
    ]
    defaults = cls()
    rows = [(f"{f.name}: {_value(getattr(defaults, f.name))}", _comment(f)) for f in dataclasses.fields(cls)]
    width = min(max(len(r[0]) for r in rows), 34) + 2
    for entry, comment in rows:  # a long entry takes its comment on the line above
        if len(entry) < width:
            lines.append(f"    {entry:<{width}}# {comment}".rstrip())
        else:
            lines += [f"    # {comment}", f"    {entry}"]
    return "\n".join(lines) + "\n"


def parameter_table(node: str) -> str:
    """The README's markdown table of one node's parameters."""
    cls, _, _ = NODES[node]
    defaults = cls()
    out = ["| parameter | default | unit | allowed | live | description |", "|---|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        meta = f.metadata
        default = _value(getattr(defaults, f.name)).replace("|", "\\|")
        rng = range_text(meta).replace("|", "\\|")
        unit = meta.get("unit") or ""
        live = "yes" if meta.get("live") else ""
        out.append(f"| `{f.name}` | `{default}` | {unit} | {rng} | {live} | {meta.get('doc', '')} |")
    return "\n".join(out)


def readme_tables() -> str:
    """The README's parameter section between its markers: one table per node."""
    parts = []
    for node in NODES:
        parts += [f"**{node}**", "", parameter_table(node), ""]
    return "\n".join(parts).rstrip() + "\n"


def write_all(root: Path | None = None) -> list[Path]:
    """Write every ``config/<node>.yaml`` and the README's tables (``make params``)."""
    base = root or CONFIG.parent
    paths = []
    for node, (_, name, _) in NODES.items():
        path = base / "config" / name
        path.write_text(param_file(node))
        paths.append(path)
    readme = base / "README.md"
    text = readme.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(head + BEGIN + "\n" + readme_tables() + END + tail)
    return [*paths, readme]


BEGIN, END = "<!-- params:begin -->", "<!-- params:end -->"

if __name__ == "__main__":
    for p in write_all():
        print(p)
