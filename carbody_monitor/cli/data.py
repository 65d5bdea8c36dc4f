"""``dataset``: field-style bags straight from the model, and a synthetic fleet archive."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from carbody_monitor import contract
from carbody_monitor.cli.args import integer, new_folder, number
from carbody_monitor.cli.common import DURATION


def add(sub: Any) -> None:
    from carbody_monitor.model.scenarios import SCENARIOS

    ds = sub.add_parser("dataset", help="write a field-style bag straight from the model")
    ds.add_argument("scenario", choices=[*sorted(SCENARIOS), "fleet"], metavar="SCENARIO",
                    help=", ".join(sorted(SCENARIOS)) + ", or fleet (a synthetic fleet archive: --cars, --days)")
    ds.add_argument("--cars", type=integer(1, 2000), default=4, help="fleet: cars, 1 to 2000 (default 4)")
    ds.add_argument("--days", type=integer(1, 3650), default=5, help="fleet: daily snapshots per car (default 5)")
    ds.add_argument("--out", type=new_folder, required=True, help="bag folder to create")
    ds.add_argument("--duration", type=DURATION, default=None, help="simulated seconds (default: the scenario's)")
    ds.add_argument("--seed", type=integer(0, 2**32 - 1), default=1, help="random seed, 0 to 2^32-1 (default 1)")
    ds.add_argument("--sample-rate", type=number(64, 65536), default=2048.0, help="Hz, 64 to 65536 (default 2048)")
    ds.add_argument("--block-size", type=integer(1, 65536), default=contract.BLOCK_SIZE,
                    help=f"samples per block message ({contract.BLOCK_SIZE})")
    ds.add_argument("--format", choices=("block", "imu"), default="block")
    ds.add_argument("--compression", choices=("zstd", "none"), default="zstd")
    ds.add_argument("--config", default=None, help="vehicle YAML (default: packaged)")
    ds.set_defaults(func=dataset)


def dataset(args: argparse.Namespace) -> int:
    from carbody_monitor.model.config import load_vehicle_config
    from carbody_monitor.offline.dataset import write_dataset
    from carbody_monitor.schema import build
    from carbody_monitor.sim.params import SimParams

    if args.scenario == "fleet":
        from carbody_monitor.fleet.synthetic import write_fleet

        path = write_fleet(args.out, args.cars, args.days, seed=args.seed, snapshot_s=args.duration or 20.0,
                           config=args.config)
        print(f"wrote {path} ({args.cars} cars x {args.days} days, truth in {path / 'truth.csv'})", file=sys.stderr)
        return 0
    base = load_vehicle_config(args.config) if args.config else None
    settings = {"seed": args.seed, "sample_rate_hz": args.sample_rate, "block_size": args.block_size}
    params = build(SimParams, {**settings, "format": args.format}, source="carbody-monitor dataset")
    path = write_dataset(args.scenario, args.out, args.duration, params, base=base, compression=args.compression)
    print(f"wrote {path}", file=sys.stderr)
    return 0
