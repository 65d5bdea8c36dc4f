"""``import``: a data logger's CSV, NPZ or WAV file as a rosbag2 bag (:mod:`carbody_monitor.offline.importer`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from carbody_monitor.cli.args import existing_file, new_folder, number, parsed

TIME_UNITS = {"s": 1.0, "ms": 1e-3}
SPEED_UNITS = {"m/s": 1.0, "km/h": 1 / 3.6}


def add(sub: Any) -> None:
    from carbody_monitor.offline.importer import parse_channel, parse_column_unit

    im = sub.add_parser("import", help="write a data logger's CSV, NPZ or WAV file as a bag")
    im.add_argument("file", type=existing_file, metavar="FILE", help=".csv (any delimiter), .npz or .wav")
    im.add_argument("--out", type=new_folder, required=True, help="bag folder to create")
    im.add_argument("--channel", action="append", type=parsed(parse_channel), default=[], required=True,
                    metavar="ROLE=COLUMN[:UNIT]",
                    help="ROLE floor, center or equipment; COLUMN a header name or 0-based index; UNIT g, mg, "
                    "m/s2 (default) or a scale per count such as 0.061mg; repeatable")
    clock = im.add_mutually_exclusive_group()
    clock.add_argument("--sample-rate", type=number(1, 1e6), default=None, metavar="HZ",
                       help="uniform samples at HZ (a WAV file says its own)")
    clock.add_argument("--time-column", type=parsed(lambda t: parse_column_unit(t, TIME_UNITS, "--time-column")),
                       default=None, metavar="NAME[:s|ms]", help="each sample's time stamp (default s)")
    clock.add_argument("--dt-column", type=parsed(lambda t: parse_column_unit(t, TIME_UNITS, "--dt-column")),
                       default=None, metavar="NAME[:s|ms]", help="time since the previous sample (default s)")
    im.add_argument("--speed-column", type=parsed(lambda t: parse_column_unit(t, SPEED_UNITS, "--speed-column")),
                    default=None, metavar="NAME[:m/s|km/h]", help="vehicle speed (default m/s)")
    im.add_argument("--rpm-column", default=None, metavar="NAME",
                    help="shaft speed in r/min, written as the reference rotor/NAME")
    im.add_argument("--json", action="store_true", help="print what was written as JSON")
    im.set_defaults(func=import_command)


def import_command(args: argparse.Namespace) -> int:
    import dataclasses

    from carbody_monitor.cli.common import print_json
    from carbody_monitor.offline.importer import ImportSpec, import_file

    spec = ImportSpec(tuple(args.channel), args.sample_rate, args.time_column, args.dt_column, args.speed_column,
                      args.rpm_column)
    res = import_file(args.file, args.out, spec)
    if args.json:
        print_json({k: (str(v) if k == "bag" else v) for k, v in dataclasses.asdict(res).items()})
    print(res.line(), file=sys.stderr)
    return 0
