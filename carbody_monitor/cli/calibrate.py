"""``calibrate``: an item's influence coefficients from bags of known states (the policy is in
:mod:`carbody_monitor.offline.calibrate`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from carbody_monitor.cli.args import existing_path, number, output_file
from carbody_monitor.cli.common import print_json
from carbody_monitor.errors import CarbodyMonitorError


def add(sub: Any) -> None:
    ca = sub.add_parser("calibrate", help="learn an item's influence coefficients from bags of known states")
    ca.add_argument("item", help="the monitored equipment item")
    ca.add_argument("--out", type=output_file, required=True, help="calibration file to write (or add the item to)")
    way = ca.add_mutually_exclusive_group(required=True)
    way.add_argument("--commissioning", type=existing_path, metavar="BAG", help="a run of known residual unbalance")
    way.add_argument(
        "--four-run", nargs=4, type=existing_path, metavar=("ORIGINAL", "T0", "T120", "T240"),
        help="the original run and three trial-mass runs at 0, 120 and 240 degrees (amplitude-only method)",
    )
    way.add_argument(
        "--trial-run", nargs=2, type=existing_path, metavar=("ORIGINAL", "TRIAL"),
        help="the original run and one trial-mass run, with phase from the recorded rotor/<item> reference",
    )
    ca.add_argument("--trial-angle-deg", type=number(-360, 360), default=0.0, help="with phase: the trial's angle")
    ca.add_argument("--unbalance-gm", type=number(0, 1000, lo_open=True), help="commissioning: the stated unbalance")
    ca.add_argument("--unbalance-std-gm", type=number(0, 1000), default=0.0, help="its standard uncertainty")
    ca.add_argument("--trial-gm", type=number(0, 1000, lo_open=True), help="four-run: trial unbalance (mass x radius)")
    ca.add_argument("--radius-m", type=number(0, 10, lo_open=True), default=None, help="correction radius (m)")
    ca.add_argument("--vehicle", default=None, help="vehicle YAML (default: the one stored in the bags)")
    ca.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    ca.set_defaults(func=calibrate)


def calibrate(args: argparse.Namespace) -> int:
    from carbody_monitor.offline import calibrate as policy

    if args.commissioning:
        if args.unbalance_gm is None:
            raise CarbodyMonitorError("calibrate --commissioning needs --unbalance-gm (the run's stated unbalance)")
        result = policy.commissioning(args.commissioning, args.item, args.unbalance_gm, args.unbalance_std_gm,
                                      args.vehicle)
    else:
        if args.trial_gm is None:
            raise CarbodyMonitorError("calibrate needs --trial-gm (the trial mass times its radius)")
        bags = list(args.trial_run or args.four_run)
        angle = args.trial_angle_deg if args.trial_run else None
        result = policy.trial_runs(bags, args.item, args.trial_gm, args.radius_m, angle, args.vehicle)
    for s, why in result.unusable.items():
        print(f"calibrate: {s} not used: {why}", file=sys.stderr)
    result.save(args.out)
    if args.json:
        print_json(result.to_json(args.out))
        return 0
    print(f"calibration of {args.item} on car {result.car} ({result.method}) written to {args.out}:")
    for s, i in result.by_sensor.items():
        print(f"  {s}: {i.gain:.4g} (m/s2)/N +- {100 * i.rel_std:.1f} % at {i.frequency_hz:.2f} Hz")
    if result.method in ("four_run", "with_phase"):
        extra = result.extra
        u, ang = extra["original_unbalance_gm"], extra["original_angle_deg"]
        line = f"  original unbalance {u:.2f} g*m at {ang:.0f} deg;"
        line += f" correction {extra['correction_gm']:.2f} g*m at {extra['correction_angle_deg']:.0f} deg"
        if "correction_mass_g" in extra:
            line += f" = {extra['correction_mass_g']:.1f} g at {args.radius_m:g} m"
        ref = "the once-per-rev mark" if result.method == "with_phase" else "the trial mass's 0 deg position"
        print(f"{line} (angles from {ref}, in the direction of rotation)")
    return 0
