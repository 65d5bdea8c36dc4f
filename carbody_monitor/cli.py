"""The ``carbody-monitor`` command.

Exit codes: 0 success, 2 bad usage or bad input (one line on stderr naming the file,
field, value and allowed range), 1 an unexpected internal error.
With ``--json`` one JSON document is printed on stdout and nothing else; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from carbody_monitor.errors import CarbodyMonitorError

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def print_json(doc: Any) -> None:
    """Print one JSON document on stdout (NaN and inf as null)."""
    sys.stdout.write(json.dumps(_json_safe(doc), indent=2) + "\n")


def _cmd_study(args: argparse.Namespace) -> int:
    from carbody_monitor.figures import study_figure
    from carbody_monitor.model.parameters import load_vehicle_config
    from carbody_monitor.model.studies import STUDIES, run_study, validation_time_history

    cfg = load_vehicle_config(args.config)
    names = list(STUDIES) if args.name == "all" else [args.name]
    results = [run_study(n, cfg) for n in names]  # validates the name before any output
    out = Path(args.out)
    docs = []
    for r in results:
        history = validation_time_history(cfg) if r.study == "validation" else None
        fig = study_figure(r, out / f"study_{r.study}.png", history)
        print(f"figure: {fig}", file=sys.stderr)
        if args.json:
            doc = r.to_json()
            doc["figure"] = str(fig)
            docs.append(doc)
        else:
            print(r.table())
            print()
    if args.json:
        print_json(docs[0] if len(docs) == 1 else {"studies": docs})
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    ns = argparse.Namespace(name="all", config=args.config, out=args.out, json=False)
    return _cmd_study(ns)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="carbody-monitor", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser("demo", help="the main job: run the studies and write their figures")
    d.add_argument("--duration", type=float, default=None, help="simulated duration, s")
    d.add_argument("--config", default=None, help="vehicle YAML (default: packaged config/vehicle.yaml)")
    d.add_argument("--out", default="out", help="output folder (default: out)")
    d.set_defaults(func=_cmd_demo)

    s = sub.add_parser("study", help="run a parameter study of the vertical model")
    s.add_argument("name", help="unbalance, mount, frequency, damping, location, validation or all")
    s.add_argument("--config", default=None, help="vehicle YAML (default: packaged config/vehicle.yaml)")
    s.add_argument("--out", default="out", help="folder for the PNG figures (default: out)")
    s.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    s.set_defaults(func=_cmd_study)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except CarbodyMonitorError as exc:
        print(f"carbody-monitor: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("carbody-monitor: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
