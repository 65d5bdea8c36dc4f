"""carbody-monitor: car-body vibration monitoring of underframe rotating equipment (offline tools).

Exit codes: 0 success, 2 bad usage or bad input (one line on stderr naming the file,
field, value and allowed range), 1 an unexpected internal error (a bug: one line, ``--debug`` for the
traceback). With ``--json`` one JSON document is printed on stdout and nothing else; progress goes to
stderr. A closed stdout (``| head``) ends the command quietly with status 141, as SIGPIPE would.
After colcon the same command is ``ros2 run carbody_monitor carbody-monitor``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from carbody_monitor import __version__
from carbody_monitor.cli_args import existing_file, existing_path, integer, new_folder, number, output_dir, output_file
from carbody_monitor.errors import CarbodyMonitorError, ConfigError

DESCRIPTION = (
    "Vibration monitoring of high-speed train car bodies with underframe rotating equipment: "
    "parameter studies of the vertical model, field-style datasets, offline analysis of rosbag2 bags, "
    "the suspension advisor and the end-to-end demo."
)
EPILOG = (
    "Exit status: 0 done, 2 bad usage or input (one line naming file, field, value and range), 1 internal "
    "error. After colcon build: ros2 run carbody_monitor carbody-monitor ..."
)


DURATION = number(0, 86400, lo_open=True)  # simulated seconds: up to a day
MAX_JOBS = max(1, min(64, 4 * (os.cpu_count() or 1)))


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
    from carbody_monitor.model.config import load_vehicle_config
    from carbody_monitor.plots.figures import study_figures
    from carbody_monitor.studies.parameter_studies import STUDIES, run_study

    cfg = load_vehicle_config(args.config)
    names = list(STUDIES) if args.name == "all" else [args.name]
    results = [run_study(n, cfg) for n in names]  # validates the name before any output
    figures = study_figures(cfg, results, Path(args.out))
    docs = []
    for r, fig in zip(results, figures, strict=True):
        print(f"figure: {fig}", file=sys.stderr)
        if args.json:
            docs.append({**r.to_json(), "figure": str(fig)})
        else:
            print(r.table())
            print()
    if args.json:
        print_json(docs[0] if len(docs) == 1 else {"studies": docs})
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from carbody_monitor.model.config import load_vehicle_config
    from carbody_monitor.plots.figures import reproduction_figures
    from carbody_monitor.studies import reproduction as rp

    cfg = load_vehicle_config(args.config)
    print("reproduce: unbalance study, validation sensitivity" + ("" if args.no_advisor else ", advisor"),
          file=sys.stderr)
    rep = rp.reproduction(cfg, advisor=not args.no_advisor)
    figures = [str(p) for p in reproduction_figures(cfg, rep, Path(args.out))]
    for p in figures:
        print(f"figure: {p}", file=sys.stderr)
    if args.json:
        print_json({**rep.to_json(), "figures": figures})
    else:
        print(rep.markdown())
    return 0


def _cmd_fleet(args: argparse.Namespace) -> int:
    if args.fleet_command == "analyze":
        from carbody_monitor.fleet.store import analyze_fleet

        run = analyze_fleet(args.archive, args.out, scheduler=args.scheduler, workers=args.workers, config=args.config)
        for e in run.errors:
            print(f"fleet analyze: {e['bag']}: {e['error']}", file=sys.stderr)
        doc = run.to_json()
        if args.json:
            print_json(doc)
        else:
            print(f"fleet analyze: {run.bags_found} bags, {run.bags_new} new, {run.rows} rows, {len(run.errors)} "
                  f"unreadable, {run.seconds:.1f} s ({run.scheduler}) -> {run.part or 'nothing new'}")
        return 0
    from carbody_monitor.fleet import maintenance as fr

    rep = fr.report(args.store, limit_gm=args.limit_gm, horizon_h=args.horizon_h)
    if args.out:
        rep["figures"] = [str(p) for p in fr.figures(rep, args.store, Path(args.out))]
        for p in rep["figures"]:
            print(f"figure: {p}", file=sys.stderr)
    if args.json:
        print_json(rep)
    else:
        print(fr.text(rep))
    return 0


def _cmd_dataset(args: argparse.Namespace) -> int:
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


def _analyze_overrides(args: argparse.Namespace) -> dict[str, Any] | None:
    ov: dict[str, Any] = {}
    if args.calibration:
        ov["calibration_file"] = str(args.calibration)
    if args.car:
        ov["car"] = args.car
    if args.monitored:
        ov["monitored"] = args.monitored
    return ov or None


def _t(v: float | None) -> str:
    """A data time from the stream's start, for the text output."""
    return "never" if v is None else f"t = {v:.1f} s"


def _item_line(name: str, e: dict[str, Any]) -> str:
    state = e["status"] + ("" if e["confirmed"] else " (unconfirmed)")
    if e["unbalance_gm"] is not None:
        est = f"unbalance {e['unbalance_gm']:.2f} ± {e['unbalance_std_gm']:.2f} g*m ({e['sensor']})"
    elif e["unbalance_bound_gm"] is not None:
        est = f"not detectable, unbalance < {e['unbalance_bound_gm']:.1f} g*m"
    else:
        est = "no estimate"
    why = e["pending"] or e["why"] or e["message"]
    return f"  {name}: {state}; {est}; first WARN {_t(e['first_warn_s'])}, first ERROR {_t(e['first_error_s'])}; {why}"


def _analysis_text(r: dict[str, Any]) -> list[str]:
    from carbody_monitor.analysis.report import peak_label

    ident = r["identity"]
    who = f"car {ident['vehicle_car']}" + (f" (id {ident['car_id']})" if ident["car_id"] else "")
    lines = [
        f"bag {r['bag']}: {r['duration_s']:.1f} s, {r['format']} at {r['sample_rate_hz']:g} Hz "
        f"({r['sample_rate_source']}); {who}, monitored {r['monitored']}",
        f"  times count from the stream's first sample, {r['stream_start_utc'] or 'unknown'}"
        f" ({r['data_time_s']:.1f} s of data analysed)",
        f"  {_lost_line(r['lost'])}",
    ]
    for topic, c in r["channels"].items():
        peaks = ", ".join(
            f"{p['frequency_hz']:.2f} Hz {peak_label(p['source'], p['harmonic'])}" for p in c["peaks"][:5]
        )
        lines.append(f"  {topic}: {c['status']}; Wk RMS {c['weighted_rms']:.4f} m/s2; peaks: {peaks or 'none'}")
    lines += [_item_line(name, e) for name, e in r["equipment"].items()]
    return lines


def _cmd_analyze(args: argparse.Namespace) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from carbody_monitor.analysis.trend import save_baselines
    from carbody_monitor.offline.analyze import analyze_safe, write_figures

    jobs = [(str(b), args.config, args.vehicle, _analyze_overrides(args), True) for b in args.bags]
    if args.jobs > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            results = list(pool.map(analyze_safe, jobs))
    else:
        results = [analyze_safe(j) for j in jobs]
    failed = [r for r in results if "error" in r]
    for r in failed:
        print(f"carbody-monitor: error: {r['error']}", file=sys.stderr)
    for r in results:
        for w in r.get("warnings", []):
            print(f"carbody-monitor: warning: {r['bag']}: {w}", file=sys.stderr)
    if args.out:
        for r in results:
            if "error" not in r:
                for fig in write_figures(r, Path(args.out)):
                    print(f"figure: {fig}", file=sys.stderr)
    if args.save_baseline:
        ok = [r for r in results if "error" not in r]
        if len(ok) != 1:
            print("carbody-monitor: error: --save-baseline needs exactly one analysable bag", file=sys.stderr)
            return 2
        save_baselines(args.save_baseline, ok[0]["baselines"])
        print(f"baseline: {args.save_baseline}", file=sys.stderr)
    public = [
        {k: v for k, v in r.items() if k not in ("psd", "frequency_hz", "trends", "truth_series", "baselines")}
        for r in results
    ]
    if args.json:
        print_json({"bags": public, "failed": len(failed)})  # one root shape whatever the number of bags
    else:
        for r in public:
            if "error" not in r:
                print("\n".join(_analysis_text(r)))
    return 2 if failed else 0


def _cmd_bag(args: argparse.Namespace) -> int:
    if args.bag_command == "info":
        from carbody_monitor.bag.info import bag_info, format_info

        infos: list[dict[str, Any]] = []
        for b in args.bag:
            try:
                infos.append(bag_info(b))
            except CarbodyMonitorError as exc:  # the others are still read; the exit status says one failed
                print(f"carbody-monitor: error: {exc}", file=sys.stderr)
                infos.append({"path": str(b), "error": str(exc)})
        failed = sum(1 for i in infos if "error" in i)
        if args.json:
            print_json(infos[0] if len(infos) == 1 and not failed else {"bags": infos, "failed": failed})
        else:
            print("\n\n".join(format_info(i) for i in infos if "error" not in i))
        return 2 if failed else 0
    if args.bag_command == "check":
        from carbody_monitor.bag.rosbag2_rules import check_bag

        problems = check_bag(args.bag)
        if problems:
            for line in problems:
                print(f"carbody-monitor: {line}", file=sys.stderr)
            summary = f"{len(problems)} finding(s) against rosbag2 jazzy's rules"
            print(f"carbody-monitor: error: {args.bag}: {summary}", file=sys.stderr)
            return 2
        print(f"{args.bag}: rosbag2 jazzy reads it (metadata.yaml and every MCAP file)")
        return 0
    from carbody_monitor.bag.recover import recover

    res = recover(args.src, args.dst)
    for w in res["warnings"]:
        print(f"carbody-monitor: warning: {w}", file=sys.stderr)
    if args.json:
        print_json(res)
        return 0
    print(
        f"recovered {res['messages']} messages into {args.dst}: "
        + ", ".join(f"{t} {n}" for t, n in res["topics"].items())
    )
    print(_lost_line(res["lost"]))
    return 0


def _runs(bag: Path, item: str, vehicle: str | None) -> tuple[str, dict[str, Any]]:
    """(car, sensor → Run) of an item at the end of a bag (detected lines only)."""
    from carbody_monitor.analysis.calibration import Run
    from carbody_monitor.offline.analyze import analyze_bag

    r = analyze_bag(str(bag), None, vehicle)
    eq = r["equipment"].get(item)
    if eq is None:
        raise CarbodyMonitorError(f"{bag}: item {item!r} is not watched (items: {', '.join(r['equipment'])})")
    runs = {
        s: Run(d["amplitude"], d["amplitude_rel_std"], d["frequency_hz"])
        for s, d in eq["detection"].items()
        if d["detected"]
    }
    if not runs:
        raise CarbodyMonitorError(f"{bag}: the 1x of {item} is detectable on no sensor; cannot calibrate from it")
    return r["car"], runs


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from carbody_monitor.analysis import calibration as cal

    extra: dict[str, Any] = {}
    if args.commissioning:
        if args.unbalance_gm is None:
            raise CarbodyMonitorError("calibrate --commissioning needs --unbalance-gm (the run's stated unbalance)")
        car, runs = _runs(args.commissioning, args.item, args.vehicle)
        by = {s: cal.commissioning(r, args.unbalance_gm, args.unbalance_std_gm) for s, r in runs.items()}
        method = "commissioning"
        extra = {"unbalance_gm": args.unbalance_gm, "unbalance_std_gm": args.unbalance_std_gm}
    else:
        if args.trial_gm is None:
            raise CarbodyMonitorError("calibrate needs --trial-gm (the trial mass times its radius)")
        bags = args.trial_run or args.four_run
        got = [_runs(b, args.item, args.vehicle) for b in bags]
        car = got[0][0]
        sensors = set.intersection(*(set(r) for _, r in got))
        if not sensors:
            raise CarbodyMonitorError(f"calibrate: no sensor detects the 1x in all {len(bags)} runs")
        results: dict[str, cal.Balancing] = {}
        unusable: dict[str, str] = {}  # a sensor whose runs do not differ beyond their noise calibrates nothing
        for s in sorted(sensors):
            try:
                if args.trial_run:
                    from carbody_monitor.offline.synchronous import synchronous_vector

                    v0, v1 = (synchronous_vector(str(b), args.item, s) for b in bags)
                    results[s] = cal.with_phase(
                        v0.value, v1.value, v0.rel_std, v1.rel_std, v0.frequency_hz, args.trial_gm,
                        args.trial_angle_deg,
                    )
                else:
                    seq = [r[s] for _, r in got]
                    results[s] = cal.four_run(seq[0], (seq[1], seq[2], seq[3]), args.trial_gm)
            except ConfigError as exc:
                unusable[s] = str(exc)
        if not results:
            s, why = next(iter(unusable.items()))
            raise ConfigError(f"{why} (on every sensor: {', '.join(unusable)})")
        for s, why in unusable.items():
            print(f"calibrate: {s} not used: {why}", file=sys.stderr)
        by = {s: r.influence for s, r in results.items()}
        best = results["equipment"] if "equipment" in results else next(iter(results.values()))
        method = "with_phase" if args.trial_run else "four_run"
        extra = {"trial_gm": args.trial_gm, **best.summary(args.radius_m)}
        if args.trial_run:
            extra["trial_angle_deg"] = args.trial_angle_deg
    cal.save(args.out, car, args.item, method, by, extra)
    doc = {"file": str(args.out), "car": car, "item": args.item, "method": method, **extra,
           "sensors": {s: {"gain_ms2_per_n": i.gain, "rel_std": i.rel_std, "frequency_hz": i.frequency_hz}
                       for s, i in by.items()}}
    if args.json:
        print_json(doc)
        return 0
    print(f"calibration of {args.item} on car {car} ({method}) written to {args.out}:")
    for s, i in by.items():
        print(f"  {s}: {i.gain:.4g} (m/s2)/N +- {100 * i.rel_std:.1f} % at {i.frequency_hz:.2f} Hz")
    if method in ("four_run", "with_phase"):
        u, ang = extra["original_unbalance_gm"], extra["original_angle_deg"]
        line = f"  original unbalance {u:.2f} g*m at {ang:.0f} deg;"
        line += f" correction {extra['correction_gm']:.2f} g*m at {extra['correction_angle_deg']:.0f} deg"
        if "correction_mass_g" in extra:
            line += f" = {extra['correction_mass_g']:.1f} g at {args.radius_m:g} m"
        ref = "the once-per-rev mark" if method == "with_phase" else "the trial mass's 0 deg position"
        print(f"{line} (angles from {ref}, in the direction of rotation)")
    return 0


def _lost_line(lost: dict[str, Any]) -> str:
    if not lost["regions"]:
        return "lost: nothing (every CRC checked)"
    topics = ", ".join(f"{t} {n}" for t, n in sorted(lost["by_topic"].items()))
    unknown = f"; {lost['uncounted_regions']} damaged region(s) of unknown content" if lost["uncounted_regions"] else ""
    return f"lost: {lost['messages']} messages ({topics or 'none counted'}){unknown}"


def _floats(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None
    if not vals or len(vals) > 20 or any(not (0 < v <= 600) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r} (allowed: 1 to 20 speeds, 0 < v <= 600 km/h)")
    return vals


def _cmd_advise(args: argparse.Namespace) -> int:
    from carbody_monitor.model.config import load_vehicle_config
    from carbody_monitor.studies.advisor import Advisor, AdvisorSettings

    cfg = load_vehicle_config(args.config)
    if args.car:
        cfg = cfg.with_car(args.car, args.item)
    item = cfg.item(args.item)
    x_bounds = (-(cfg.vehicle.L / 2 - 1.0), cfg.vehicle.L / 2 - 1.0) if args.location else None
    settings = AdvisorSettings(
        objective=args.objective,
        speeds_kmh=args.speeds,
        weight_center=args.weight_center,
        weight_floor=args.weight_floor,
        max_deflection_m=args.max_deflection_mm * 1e-3,
        max_stroke_m=args.max_stroke_mm * 1e-3,
        margin=args.margin,
        x_bounds_m=x_bounds,
    )
    print(
        f"advise {item.name}: searching mount frequency and damping"
        + (" and location" if args.location else "")
        + " ...",
        file=sys.stderr,
    )
    adv = Advisor(cfg, item.name, settings, args.unbalance_gm).advise()
    doc = adv.to_json()
    if args.out:
        from carbody_monitor.plots.figures import advice_map

        fig = advice_map(
            adv.grid,
            (adv.current["f_mount_hz"], adv.current["xi_mount"]),
            (adv.recommended["f_mount_hz"], adv.recommended["xi_mount"]),
            Path(args.out) / f"advise_{item.name}.png",
            f"mount of {item.name}",
        )
        doc["figure"] = str(fig)
        print(f"figure: {fig}", file=sys.stderr)
    if args.json:
        print_json(doc)
        return 0
    c, r, iso, dva = adv.current, adv.recommended, adv.isolation, adv.dva_effect
    unit = {"comfort": "m/s2 (Wk RMS)", "line": "m/s2 (0-pk)", "absorber": "(m/s2)/m"}.get(adv.objective, "(relative)")
    print(f"{item.name} (rotor {iso['rotor_hz']:g} Hz), speeds {', '.join(f'{v:g}' for v in settings.speeds_kmh)} km/h")
    print(
        f"  current:     f_e {c['f_mount_hz']:.2f} Hz, xi {c['xi_mount']:.3f}, x {c['x_m']:.2f} m, "
        f"k {c['k_mount_n_per_m'] / 1e6:.3f} MN/m -> {adv.objective} {adv.objective_current:.5g} {unit}"
    )
    print(
        f"  recommended: f_e {r['f_mount_hz']:.2f} Hz, xi {r['xi_mount']:.3f}, x {r['x_m']:.2f} m, "
        f"k {r['k_mount_n_per_m'] / 1e6:.3f} MN/m -> {adv.objective} {adv.objective_recommended:.5g} {unit} "
        f"({doc['improvement_percent']:.1f} % better)"
    )
    print(
        f"  rotor line on the floor: {1e3 * iso['floor_1x_current']:.3f} -> {1e3 * iso['floor_1x_recommended']:.3f}"
        f" mm/s2 ({iso['isolation_percent']:.1f} % isolation); band {iso['band_hz_lo']:.1f}-{iso['band_hz_hi']:.1f} Hz"
        f" at {iso['band_speed_kmh']:g} km/h: {iso['band_reduction_percent']:.1f} % lower"
    )
    print(
        f"  DVA effect at the first bending ({dva['first_bending_hz']:.2f} Hz): centre FRF peak "
        f"{dva['reduction_percent']:.1f} % lower"
    )
    print("  sensitivity (objective change): " + ", ".join(f"{k} {v:+.1f} %" for k, v in adv.sensitivity.items()))
    print(
        f"  constraints: static deflection {r['static_deflection_mm']:.1f} mm <= {args.max_deflection_mm:g} mm, "
        f"stroke RMS {adv.constraints['stroke_rms_mm']:.3f} mm <= {args.max_stroke_mm:g} mm, "
        f"f_e >= {100 * args.margin:.0f} % away from 1x and 2x"
    )
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from carbody_monitor.demo.run import format_report, run_demo

    report = run_demo(args.duration, args.out, args.time_scale, studies=not args.no_studies)
    print(format_report(report))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="carbody-monitor", description=DESCRIPTION, epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"carbody-monitor {__version__}")
    p.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    d = sub.add_parser("demo", help="the main job: simulator, monitor and recorder end to end")
    d.add_argument("--duration", type=DURATION, default=900.0, help="simulated seconds (default 900, at most a day)")
    d.add_argument("--time-scale", type=number(0, 1000, lo_open=True), default=20.0, help="simulated s per wall s")
    d.add_argument("--out", type=output_dir, default="out", help="folder for the bag, figures and report (out)")
    d.add_argument("--no-studies", action="store_true", help="skip the study figures")
    d.set_defaults(func=_cmd_demo)

    s = sub.add_parser("study", help="run a parameter study of the vertical model")
    s.add_argument("name", help="unbalance, mount, frequency, damping, location, validation or all")
    s.add_argument("--config", default=None, help="vehicle YAML (default: packaged config/vehicle.yaml)")
    s.add_argument("--out", type=output_dir, default="out", help="folder for the PNG figures (default: out)")
    s.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    s.set_defaults(func=_cmd_study)

    rp = sub.add_parser("reproduce", help="the source's results against the model's (docs/reproduction.md)")
    rp.add_argument("--config", default=None, help="vehicle YAML (default: packaged config/vehicle.yaml)")
    rp.add_argument("--out", type=output_dir, default="out", help="folder for the PNG figures (default: out)")
    rp.add_argument("--no-advisor", action="store_true", help="skip the advisor comparison (the slow part)")
    rp.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    rp.set_defaults(func=_cmd_reproduce)

    from carbody_monitor.model.scenarios import SCENARIOS
    from carbody_monitor.studies.advisor import OBJECTIVES

    ds = sub.add_parser("dataset", help="write a field-style bag straight from the model")
    ds.add_argument("scenario", choices=[*sorted(SCENARIOS), "fleet"], metavar="SCENARIO",
                    help=", ".join(sorted(SCENARIOS)) + ", or fleet (a synthetic fleet archive: --cars, --days)")
    ds.add_argument("--cars", type=integer(1, 2000), default=4, help="fleet: cars, 1 to 2000 (default 4)")
    ds.add_argument("--days", type=integer(1, 3650), default=5, help="fleet: daily snapshots per car (default 5)")
    ds.add_argument("--out", type=new_folder, required=True, help="bag folder to create")
    ds.add_argument("--duration", type=DURATION, default=None, help="simulated seconds (default: the scenario's)")
    ds.add_argument("--seed", type=integer(0, 2**32 - 1), default=1, help="random seed, 0 to 2^32-1 (default 1)")
    ds.add_argument("--sample-rate", type=number(64, 65536), default=2048.0, help="Hz, 64 to 65536 (default 2048)")
    ds.add_argument("--block-size", type=integer(1, 65536), default=256, help="samples per block message (256)")
    ds.add_argument("--format", choices=("block", "imu"), default="block")
    ds.add_argument("--compression", choices=("zstd", "none"), default="zstd")
    ds.add_argument("--config", default=None, help="vehicle YAML (default: packaged)")
    ds.set_defaults(func=_cmd_dataset)

    an = sub.add_parser("analyze", help="analyse bags offline (no ROS needed)")
    an.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag folder or .mcap file (several allowed)")
    an.add_argument("--config", default=None, help="analysis YAML (ROS parameter file, default: packaged)")
    an.add_argument("--vehicle", default=None, help="vehicle YAML (default: the one stored in the bag)")
    an.add_argument("--out", type=output_dir, default=None, help="folder for PSD and trend figures")
    an.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    an.add_argument("--jobs", type=integer(1, MAX_JOBS), default=1, help=f"worker processes, 1 to {MAX_JOBS}")
    an.add_argument(
        "--save-baseline",
        type=output_file,
        default=None,
        metavar="FILE",
        help="write the learned 1x baselines (JSON) for analysis_node's baseline_file",
    )
    an.add_argument("--calibration", type=existing_file, default=None, help="calibration file from `calibrate`")
    an.add_argument("--car", default=None, help="car of the vehicle config the bags come from (default: the bag's)")
    an.add_argument("--monitored", default=None, metavar="ITEM",
                    help="item carrying the equipment sensor (default: the bag's)")
    an.set_defaults(func=_cmd_analyze)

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
    ca.set_defaults(func=_cmd_calibrate)

    ad = sub.add_parser("advise", help="recommend mount frequency, damping (and location) of a rotating item")
    ad.add_argument("item", help="equipment item of the vehicle config")
    ad.add_argument("--config", default=None, help="vehicle YAML (default: packaged)")
    ad.add_argument("--car", default=None, help="car of the vehicle config (default: the config's)")
    ad.add_argument("--speeds", type=_floats, default=(200.0, 300.0, 350.0), help="km/h, e.g. 200,300,350")
    ad.add_argument("--unbalance-gm", type=number(0, 1000), default=None, help="g*m to design for (the item's)")
    ad.add_argument("--location", action="store_true", help="also search the location x_e")
    ad.add_argument(
        "--objective", choices=OBJECTIVES, default="comfort",
        help="comfort (default: ISO 2631 Wk RMS at the centre and above the item), line (the rotor line on the "
        "floor above the item), absorber (the centre response at the first bending), balanced (comfort and line, "
        "each against the current mount)",
    )
    ad.add_argument("--weight-center", type=number(0, 1000), default=1.0, help="objective weight of the centre RMS")
    ad.add_argument("--weight-floor", type=number(0, 1000), default=1.0, help="objective weight of the floor RMS")
    ad.add_argument("--max-deflection-mm", type=number(0, 1000, lo_open=True), default=25.0, help="static limit, mm")
    ad.add_argument("--max-stroke-mm", type=number(0, 1000, lo_open=True), default=5.0, help="RMS mount stroke, mm")
    ad.add_argument("--margin", type=number(0, 0.9), default=0.2, help="relative distance of f_e from 1x and 2x")
    ad.add_argument("--json", action="store_true")
    ad.add_argument("--out", type=output_dir, default=None, help="folder for the objective map")
    ad.set_defaults(func=_cmd_advise)

    fl = sub.add_parser("fleet", help="the depot: analyse an archive of many cars on Dask, report on it")
    fsub = fl.add_subparsers(dest="fleet_command", required=True, parser_class=_Parser)
    fa = fsub.add_parser("analyze", help="every bag of ARCHIVE into the Parquet store (new bags only)")
    fa.add_argument("archive", type=existing_path, metavar="ARCHIVE", help="folder of bags (any depth)")
    fa.add_argument("--out", required=True, metavar="STORE", help="Parquet store folder (created, or added to)")
    fa.add_argument("--scheduler", default="local",
                    help="local (an in-process Dask LocalCluster, default), tcp://HOST:8786, or serial")
    fa.add_argument("--workers", type=integer(1, 256), default=2, help="local cluster worker processes (2)")
    fa.add_argument("--config", default=None, help="analysis YAML (ROS parameter file, default: packaged)")
    fa.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    fr_ = fsub.add_parser("report", help="rankings, time to limit, outliers, maintenance list (DuckDB)")
    fr_.add_argument("store", type=existing_path, metavar="STORE", help="the store of fleet analyze")
    fr_.add_argument("--limit-gm", type=number(0, 1000, lo_open=True), default=4.8,
                     help="unbalance limit in g*m (default 4.8: the monitor's ERROR level)")
    fr_.add_argument("--horizon-h", type=number(0, 1e6), default=500.0,
                     help="operating hours ahead in which a projected limit calls for maintenance (500)")
    fr_.add_argument("--out", type=output_dir, default=None, help="folder for the PNG figures")
    fr_.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    fl.set_defaults(func=_cmd_fleet)

    bg = sub.add_parser("bag", help="bag tools: info, check, recover")
    bsub = bg.add_subparsers(dest="bag_command", required=True, parser_class=_Parser)
    bi = bsub.add_parser("info", help="topics, types, counts, duration, sample rate")
    bi.add_argument("bag", nargs="+", metavar="BAG", help="rosbag2 bag folder or .mcap file (several allowed)")
    bi.add_argument("--json", action="store_true")
    bc = bsub.add_parser("check", help="would ros2 bag info/play (rosbag2 jazzy) read it? lists every reason not")
    bc.add_argument("bag", metavar="BAG", help="rosbag2 bag folder")
    br = bsub.add_parser("recover", help="rebuild a valid bag from a crashed recording")
    br.add_argument("src", metavar="IN", help="crashed bag folder or .mcap file")
    br.add_argument("dst", metavar="OUT", type=new_folder, help="new bag folder to write (must not exist)")
    br.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    bg.set_defaults(func=_cmd_bag)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers, not at interpreter exit
        return code
    except CarbodyMonitorError as exc:
        print(f"carbody-monitor: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("carbody-monitor: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (| head): stop quietly; point stdout at /dev/null so that the
        # interpreter's final flush does not raise again (Python docs, signal module, "Note on SIGPIPE")
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except Exception as exc:  # the one place internal errors are turned into a status
        if args.debug:
            traceback.print_exc()
        where = traceback.extract_tb(exc.__traceback__)[-1]
        print(
            f"carbody-monitor: internal error (a bug, please report it): {type(exc).__name__}: {exc} "
            f"[{Path(where.filename).name}:{where.lineno}]" + ("" if args.debug else "; --debug shows the traceback"),
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
