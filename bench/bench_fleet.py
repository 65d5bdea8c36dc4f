"""Benchmark of ``fleet analyze``: serial against Dask with 1 and 2 worker processes on one synthetic archive.

The archive (``dataset fleet``, default 40 cars x 7 days of 20 s snapshots, 280 bags) is written once into
``--archive`` (kept for later runs). Each run analyses every bag into a fresh store; bags per second of wall time
are compared: Dask with 1 worker against serial (the scheduler's overhead, target within 15 %) and 2 workers against
1 (the scaling, target >= 1.8x on 2 cores, issue 27). The same two rows are also measured on a cluster that is
already running, as a depot keeps one (``--scheduler tcp://``, its workers having run the archive once): the
scheduler and the scaling without the cluster's start, each the best of ``--repeat`` runs on its cluster, with the
CPU its workers used a bag (each worker's own count, read before and after the run): whether two workers analyse a
bag as cheaply as one, apart from the fixed costs in a run's wall time (this process's import of Dask among them).
Serial, Dask 1 and Dask 2 run ``--repeat`` times each (default 3), alternating, and each configuration's best run
counts, as does the baseline's best: single runs on this machine drift by tens of percent (one whole run read Dask 1
worker at 0.76 of serial, a rerun of the same code alone at 0.96; a single run on a running cluster read 2 workers
at 1.37x of 1). The stores of all runs must be equal. Each run is a fresh process (a user's run: no cluster, no
worker server and no cache left by the run before), timed from after its imports. Every process runs with one
BLAS/OpenMP thread — what Dask's nanny sets for its workers — so that "1 worker against serial" compares the
scheduler, not two BLAS threads against one (with numpy's default threads the serial run is ~10 % faster on 2
cores). Also printed: the analysis cost per recorded hour (serial seconds per hour of snapshots), from which the
README sizes a cluster for a fleet.

Baseline of the serial run (issue 27): a loop over the same bags in this process that iterates each file's
messages with the ``mcap`` reader (CRCs checked), takes the float32 samples of the accelerometer blocks and runs
one ``scipy.signal.welch`` per channel per bag with the monitor's segment length — the least a Python loop does
to get a PSD out of every bag. Target: serial time per bag <= 1.0x the baseline's.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # before numpy is imported
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from carbody_monitor.bag.mcap_writer import ROSBAG2_CHUNK_SIZE  # noqa: E402
from carbody_monitor.fleet.run import analyze_fleet  # noqa: E402
from carbody_monitor.fleet.store import read_store, same_rows  # noqa: E402


def baseline_loop(archive: Path, nperseg: int, noverlap: int) -> tuple[float, int]:
    """Seconds for the baseline over every bag of ``archive``, and the bags it read."""
    import numpy as np
    from mcap.reader import make_reader
    from scipy.signal import welch

    files = sorted(archive.rglob("*.mcap"))
    t0 = time.perf_counter()
    for path in files:
        vals: dict[str, list[Any]] = {}
        with open(path, "rb") as f:
            for _schema, channel, message in make_reader(f, validate_crcs=True).iter_messages():
                if "/accel/" in channel.topic and not channel.topic.endswith("stream_info"):
                    vals.setdefault(channel.topic, []).append(_block(message.data))
        for v in vals.values():
            welch(np.concatenate(v).astype(float), 2048.0, nperseg=nperseg, noverlap=noverlap)
    return time.perf_counter() - t0, len(files)


def _block(d: bytes) -> Any:
    """The float32 samples of a Float32MultiArray's CDR, read at their offsets."""
    import numpy as np

    # header(4) layout.dim: count u32 (1), label string, size u32, stride u32; data_offset u32; data: count u32, f32s
    n_dim = int.from_bytes(d[4:8], "little")
    pos = 8
    for _ in range(n_dim):
        ln = int.from_bytes(d[pos : pos + 4], "little")
        pos += 4 + ln
        pos += (-(pos - 4)) % 4 + 8
    pos += 4  # data_offset
    n = int.from_bytes(d[pos : pos + 4], "little")
    return np.frombuffer(d, "<f4", n, pos + 4)


def one_run(scheduler: str, workers: int, archive: str, store: str) -> dict[str, float]:
    """``analyze_fleet`` timed in this process, the analysis stack imported before the clock starts (as the
    baseline's libraries are before its clock)."""
    import scipy.signal  # noqa: F401

    import carbody_monitor.offline.analyze  # noqa: F401

    t0 = time.perf_counter()
    run = analyze_fleet(archive, store, scheduler=scheduler, workers=workers, progress=lambda i, n, p: None)
    return {"seconds": time.perf_counter() - t0, "bags": run.bags_new}


#: a cluster as a depot keeps one running: a scheduler and N worker processes with the local cluster's settings
#: and environment (glibc's malloc thresholds: the README's advice for a depot's workers), in a process of its own,
#: its address printed, open until its stdin closes
CLUSTER = r"""
import sys
import dask
from carbody_monitor.fleet.run import _start_forkserver, local_cluster, worker_settings
_start_forkserver()  # as analyze_fleet starts its local cluster's: the workers' environment and the analysis
with dask.config.set(worker_settings()):
    cluster = local_cluster(int(sys.argv[1]))
    print(cluster.scheduler_address, flush=True)
    sys.stdin.read()
    cluster.close()
"""


def workers_cpu(address: str) -> float:
    """The CPU seconds the worker processes of the cluster at ``address`` have used so far, each by its own count
    (its tasks, its event loop, its connections)."""
    from dask.distributed import Client

    with Client(address, timeout=10) as client:
        return float(sum(client.run(time.process_time).values()))


def warm_run(workers: int, archive: str, tmp: Path, repeat: int) -> dict[str, float]:
    """``analyze_fleet`` on a cluster that is already running (``--scheduler tcp://``, a depot's), after one run
    of the whole archive on it (its workers have imported the analysis, as after a depot's first job): the best
    of ``repeat`` runs, each into a fresh store (the last one's is ``warm<workers>``), with the CPU its workers used
    (``worker_cpu_s``, read before and after it from this process: whether two workers analyse a bag as cheaply
    as one, apart from the wall time's fixed costs)."""
    proc = subprocess.Popen([sys.executable, "-c", CLUSTER, str(workers)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdin is not None and proc.stdout is not None
    try:
        address = proc.stdout.readline().strip()
        if not address.startswith("tcp://"):
            raise SystemExit(f"the benchmark's cluster did not start (it printed {address!r})")
        one_run(address, workers, archive, str(tmp / f"warm{workers}_first"))
        runs = []
        for rep in range(repeat):
            store = tmp / f"warm{workers}"
            shutil.rmtree(store, ignore_errors=True)
            cpu0 = workers_cpu(address)
            runs.append(one_run(address, workers, archive, str(store)))
            runs[-1]["worker_cpu_s"] = workers_cpu(address) - cpu0
            print(f"warm cluster, {workers} worker(s), run {rep + 1}: {runs[-1]['seconds']:.1f} s", file=sys.stderr,
                  flush=True)
        return min(runs, key=lambda r: r["seconds"])
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)


def main() -> int:
    if sys.argv[1:2] == ["--run"]:  # one configuration, in its own process (see below)
        sched, workers, archive_s, store_s = sys.argv[2:6]
        print(json.dumps(one_run(sched, int(workers), archive_s, store_s)))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cars", type=int, default=40)
    ap.add_argument("--days", type=int, default=7)
    ap.add_argument("--snapshot-s", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each configuration and of the baseline, alternating; the best of each")
    ap.add_argument("--archive", default=str(Path(tempfile.gettempdir()) / "carbody_bench_fleet"))
    a = ap.parse_args()
    archive = Path(a.archive)
    # an archive written with other chunks (before rosbag2's 768 KiB) is written again
    marker = archive / f".complete-{a.cars}x{a.days}x{a.snapshot_s:g}-c{ROSBAG2_CHUNK_SIZE // 1024}k"
    if not marker.exists():
        shutil.rmtree(archive, ignore_errors=True)
        print(f"writing the archive {archive} ({a.cars} x {a.days} bags) ...", file=sys.stderr, flush=True)
        # imported here, not at the top: a local cluster's worker imports this file again as its main module
        # (multiprocessing's forkserver children do), and the archive writer brings the simulator and
        # scipy.signal (0.4 s a worker, for nothing). The `carbody-monitor` script's main module adds 0.02 s
        # to what the worker server preloads, so a worker here starts as a user's does.
        from carbody_monitor.fleet.synthetic import write_fleet

        write_fleet(archive, a.cars, a.days, seed=11, snapshot_s=a.snapshot_s)
        marker.touch()
    results = {}
    stores = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(a.repeat):  # alternating, each configuration's best: this machine's speed drifts by tens of %
            for name, sched, workers in (("serial", "serial", 1), ("dask1", "local", 1), ("dask2", "local", 2)):
                store = Path(tmp) / f"{name}_{rep}"
                # each run in a fresh process, as a user's: no cluster, worker server or cache left by the one before
                out = subprocess.run([sys.executable, __file__, "--run", sched, str(workers), str(archive),
                                      str(store)], capture_output=True, text=True, check=True)
                run = json.loads(out.stdout.splitlines()[-1])
                dt = run["seconds"]  # including the cluster's start
                print(f"{name}: {run['bags']} bags in {dt:.1f} s", file=sys.stderr, flush=True)
                stores[f"{name}_{rep}"] = read_store(store).to_pylist()
                if name not in results or dt < results[name]["seconds"]:
                    results[name] = {"seconds": dt, "bags": run["bags"], "bags_per_s": run["bags"] / dt}
        for workers in (1, 2):
            run = warm_run(workers, str(archive), Path(tmp), a.repeat)
            results[f"warm{workers}"] = {"seconds": run["seconds"], "bags": run["bags"],
                                         "bags_per_s": run["bags"] / run["seconds"],
                                         "worker_cpu_ms_per_bag": 1e3 * run["worker_cpu_s"] / run["bags"]}
            stores[f"warm{workers}"] = read_store(Path(tmp) / f"warm{workers}").to_pylist()
            print(f"warm cluster, {workers} worker(s): {run['bags']} bags in {run['seconds']:.1f} s", file=sys.stderr,
                  flush=True)
    equal = all(same_rows(rows, stores["serial_0"]) for rows in stores.values())
    from carbody_monitor.analysis.params import load_analysis_params

    p = load_analysis_params()
    nperseg = round(2048.0 / p.resolution_hz)
    base_s, base_bags = min(baseline_loop(archive, nperseg, round(p.overlap * nperseg)) for _ in range(a.repeat))
    print(f"baseline: {base_bags} bags in {base_s:.1f} s", file=sys.stderr, flush=True)
    hours = a.cars * a.days * a.snapshot_s / 3600
    doc = {
        "bags": results["serial"]["bags"],
        "serial_bags_per_s": results["serial"]["bags_per_s"],
        "dask1_bags_per_s": results["dask1"]["bags_per_s"],
        "dask2_bags_per_s": results["dask2"]["bags_per_s"],
        "dask1_vs_serial": results["dask1"]["bags_per_s"] / results["serial"]["bags_per_s"],
        "scaling": results["dask2"]["bags_per_s"] / results["dask1"]["bags_per_s"],
        "warm1_bags_per_s": results["warm1"]["bags_per_s"],
        "warm2_bags_per_s": results["warm2"]["bags_per_s"],
        "warm1_vs_serial": results["warm1"]["bags_per_s"] / results["serial"]["bags_per_s"],
        "warm_scaling": results["warm2"]["bags_per_s"] / results["warm1"]["bags_per_s"],
        "warm1_worker_cpu_ms_per_bag": results["warm1"]["worker_cpu_ms_per_bag"],
        "warm2_worker_cpu_ms_per_bag": results["warm2"]["worker_cpu_ms_per_bag"],
        "stores_equal": equal,
        "cpu_s_per_recorded_hour": results["serial"]["seconds"] / hours,
        "serial_ms_per_bag": 1e3 * results["serial"]["seconds"] / results["serial"]["bags"],
        "baseline_ms_per_bag": 1e3 * base_s / base_bags,
    }
    doc["serial_vs_baseline"] = doc["serial_ms_per_bag"] / doc["baseline_ms_per_bag"]
    if a.json:
        print(json.dumps(doc))
    else:
        print(f"fleet analyze, {doc['bags']} bags: serial {doc['serial_bags_per_s']:.2f} bags/s, Dask 1 worker "
              f"{doc['dask1_bags_per_s']:.2f} ({doc['dask1_vs_serial']:.2f} of serial), 2 workers "
              f"{doc['dask2_bags_per_s']:.2f} ({doc['scaling']:.2f}x of 1); on a running cluster 1 worker "
              f"{doc['warm1_bags_per_s']:.2f} ({doc['warm1_vs_serial']:.2f} of serial), 2 workers "
              f"{doc['warm2_bags_per_s']:.2f} ({doc['warm_scaling']:.2f}x of 1), the workers' CPU a bag "
              f"{doc['warm1_worker_cpu_ms_per_bag']:.1f} and {doc['warm2_worker_cpu_ms_per_bag']:.1f} ms; "
              f"stores equal: {equal}; "
              f"{doc['cpu_s_per_recorded_hour']:.0f} CPU s per recorded hour; serial {doc['serial_ms_per_bag']:.1f} "
              f"ms/bag against the mcap+welch loop's {doc['baseline_ms_per_bag']:.1f}: "
              f"{doc['serial_vs_baseline']:.2f}x (target <= 1.0x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
