"""Small modules whose names say what they hold: no module over 350 lines, no function over 80."""

from __future__ import annotations

import ast

from testpaths import ROOT

MAX_MODULE_LINES = 350
MAX_FUNCTION_LINES = 80


def _sources():
    return sorted([*(ROOT / "carbody_monitor").rglob("*.py"), *(ROOT / "sim_node").rglob("*.py")])


def test_no_module_is_longer_than_350_lines():
    lines = {str(p.relative_to(ROOT)): len(p.read_text().splitlines()) for p in _sources()}
    long = {name: n for name, n in lines.items() if n > MAX_MODULE_LINES}
    assert long == {}


def test_no_function_is_longer_than_80_lines():
    long = {}
    for p in _sources():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                if n > MAX_FUNCTION_LINES:
                    long[f"{p.relative_to(ROOT)}:{node.lineno} {node.name}"] = n
    assert long == {}
