"""The depot: a synthetic fleet (cars drawn within the tolerances, nominal configs in the bags) analysed on a Dask
LocalCluster with 2 worker processes equals the serial analysis; the report ranks and projects against the truth;
a corrupt bag is listed and skipped; a second run does nothing new; the maintenance rules on a crafted store."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import spearmanr

from carbody_monitor.fleet.maintenance import report, time_to_limit
from carbody_monitor.fleet.run import analyze_fleet
from carbody_monitor.fleet.store import SCHEMA, empty_row, read_store, same_rows, same_value, table
from carbody_monitor.fleet.synthetic import write_fleet

CARS, DAYS = 6, 4
QUIET = lambda i, n, p: None  # noqa: E731


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fleet")
    archive = write_fleet(tmp / "archive", CARS, DAYS, seed=4, snapshot_s=20.0)
    (archive / "T001" / "car003" / "snapshot_0001" / "snapshot_0001_0.mcap").write_bytes(
        np.random.default_rng(1).bytes(5000)
    )  # a corrupt bag: not an MCAP file any more
    serial = analyze_fleet(archive, tmp / "serial", scheduler="serial", progress=QUIET)
    dask = analyze_fleet(archive, tmp / "dask", scheduler="local", workers=2, progress=QUIET)
    with open(archive / "truth.csv") as f:
        truth = {r["car"]: r for r in csv.DictReader(f)}
    return tmp, archive, serial, dask, truth


def test_the_dask_store_equals_the_serial_analysis(fleet):
    tmp, _, serial, dask, _ = fleet
    assert serial.bags_found == dask.bags_found == CARS * DAYS
    a, b = read_store(tmp / "serial").to_pylist(), read_store(tmp / "dask").to_pylist()
    assert len(a) == len(b) == CARS * DAYS
    for r, s in zip(a, b, strict=True):
        assert all(same_value(r[k], s[k]) for k, _ in SCHEMA), {
            k: (r[k], s[k]) for k, _ in SCHEMA if not same_value(r[k], s[k])
        }


def test_a_corrupt_bag_is_listed_and_does_not_stop_the_job(fleet):
    tmp, _, serial, dask, _ = fleet
    for run in (serial, dask):
        assert [e["bag"] for e in run.errors] == ["T001/car003/snapshot_0001"]
        assert "MCAP" in run.errors[0]["error"]
    rows = read_store(tmp / "dask").to_pylist()
    assert sum(r["status"] != "ERROR" for r in rows) == CARS * DAYS - 1
    rep = report(tmp / "dask")
    assert rep["errors"][0]["bag"] == "T001/car003/snapshot_0001"
    assert any(m["action"] == "check recorder" for m in rep["maintenance"])


def test_a_second_run_does_nothing_new(fleet):
    tmp, archive, _, _, _ = fleet
    parts = sorted((tmp / "dask").glob("part-*.parquet"))
    again = analyze_fleet(archive, tmp / "dask", scheduler="local", workers=2, progress=QUIET)
    assert again.bags_new == 0 and again.rows == 0 and again.part is None
    assert sorted((tmp / "dask").glob("part-*.parquet")) == parts


def test_the_ranking_and_the_time_to_limit_hold_against_the_truth(fleet):
    tmp, _, _, _, truth = fleet
    rep = report(tmp / "dask", limit_gm=4.8)
    items = {r["car"]: r for r in rep["items"]}
    assert set(items) == set(truth)
    last_h = {c: float(t["h0"]) + (DAYS - 1) * float(t["hours_per_day"]) for c, t in truth.items()}
    true_now = {c: float(t["u0_gm"]) + float(t["rate_gm_per_h"]) * (last_h[c] - float(t["h0"]))
                for c, t in truth.items()}
    cars = sorted(truth)
    rho = spearmanr([items[c]["unbalance_gm"] for c in cars], [true_now[c] for c in cars]).statistic
    assert rho >= 0.9
    growing = [c for c in cars if float(truth[c]["rate_gm_per_h"]) > 0]
    assert len(growing) >= 3
    inside = 0
    for c in growing:
        t_true = max((4.8 - true_now[c]) / float(truth[c]["rate_gm_per_h"]), 0.0)  # past the limit: now
        lo, hi = items[c]["hours_to_limit_interval"]
        hi = math.inf if hi == "inf" else hi
        inside += lo <= t_true <= hi
    assert inside >= 0.9 * len(growing)
    # the ranking by growth puts a growing car first
    assert rep["ranking_growth"][0].split("/")[1] in growing


def test_time_to_limit_by_hand():
    h = np.array([0.0, 10.0, 20.0, 30.0])
    u = 2.0 + 0.05 * h  # 3.5 g*m now, limit 4.5: 20 h
    slope, _, t, (lo, hi), now = time_to_limit(h, u, 4.5, 0.05)
    assert slope == pytest.approx(0.05) and now == pytest.approx(3.5) and t == pytest.approx(20.0)
    # a 5 % scale error of the estimates: (4.5 (1 +- 0.1) - 3.5) / 0.05
    assert lo == pytest.approx(11.0) and hi == pytest.approx(29.0)
    assert time_to_limit(h, np.full(4, 2.0), 4.5, 0.05)[2] == math.inf


def _crafted(tmp: Path) -> Path:
    rows = []
    rng = np.random.default_rng(2)
    for k in range(9):
        for day in range(3):
            u = 2.0 + 0.1 * rng.standard_normal() if k != 8 else 9.0  # car09: three times its peers
            row = empty_row(bag=f"T1/car{k + 1:02d}/s{day}", train="T1", car=f"car{k + 1:02d}", item="fan",
                       operating_hours=1000.0 + 16 * day, unbalance_gm=u, unbalance_std_gm=0.1, model_rel=0.05,
                       status="OK", mount_hz=12.0 if k != 2 else 9.0, mount_configured_hz=12.0, mount_status="OK",
                       sensor_faults="equipment:ERROR" if k == 5 and day > 0 else "")
            rows.append(row)
    store = tmp / "store"
    store.mkdir()
    pq.write_table(table(rows), store / "part-0.parquet")
    return store


def test_maintenance_rules_on_a_crafted_store(tmp_path):
    rep = report(_crafted(tmp_path), limit_gm=4.8)
    acts = {(m["car"], m["action"]) for m in rep["maintenance"]}
    assert ("car09", "clean or balance") in acts  # 9 g*m
    assert ("car03", "inspect mount") in acts  # 9 Hz against 12 Hz configured
    assert ("car06", "replace sensor") in acts  # equipment channel faulty in 2 of its last 3 bags
    assert len(acts) == 3
    assert [(o["car"], o["measure"]) for o in rep["outliers"]] == [("car09", "unbalance")]
    assert rep["ranking_unbalance"][0] == "T1/car09/fan"


def test_the_cli_reports_json_and_figures(fleet, tmp_path):
    tmp, _, _, _, _ = fleet
    res = subprocess.run([sys.executable, "-m", "carbody_monitor.cli", "fleet", "report", str(tmp / "dask"),
                          "--json", "--out", str(tmp_path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert len(doc["items"]) == CARS and all(Path(p).stat().st_size > 10_000 for p in doc["figures"])
    res = subprocess.run([sys.executable, "-m", "carbody_monitor.cli", "fleet", "report", str(tmp_path / "nope")],
                         capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


def test_a_real_scheduler_address_gives_the_same_store(fleet, tmp_path):
    """`--scheduler tcp://HOST:PORT`: a `dask scheduler` and a `dask worker` as their own processes."""
    import contextlib
    import time

    tmp, archive, _, _, _ = fleet
    dask_cli = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched_file = tmp_path / "scheduler.json"
    sched = subprocess.Popen([*dask_cli, "--scheduler-file", str(sched_file), "--port", "0", "--no-dashboard",
                              "--host", "127.0.0.1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        end, address = time.monotonic() + 30, ""
        while not address and time.monotonic() < end:  # the file appears before the scheduler has written it
            time.sleep(0.1)
            with contextlib.suppress(OSError, ValueError):
                address = json.loads(sched_file.read_text()).get("address", "")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        run = analyze_fleet(archive, tmp_path / "store", scheduler=address, workers=1, progress=QUIET)
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)
    assert address.startswith("tcp://") and run.scheduler == address
    a, b = read_store(tmp / "serial").to_pylist(), read_store(tmp_path / "store").to_pylist()
    assert same_rows(a, b)


def test_a_small_store_reports_cleanly_no_empty_figure_no_false_outlier(tmp_path):
    """3 cars, 2 days: no warning of any library, '-' for a null (never 0.00 or None), no outlier called from 3
    cars, the growth figure only with a grower to draw."""
    import warnings

    archive = write_fleet(tmp_path / "archive", 3, 2, seed=9, snapshot_s=20.0)
    analyze_fleet(archive, tmp_path / "store", scheduler="serial", progress=QUIET)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an All-NaN slice or an empty legend fails the test
        res = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-m", "carbody_monitor.cli", "fleet",
                              "report", str(tmp_path / "store"), "--out", str(tmp_path / "fig")],
                             capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "Warning" not in res.stderr and "None" not in res.stdout and " 0.00 " not in res.stdout
    doc = report(tmp_path / "store")
    assert doc["outliers"] == []  # fewer than 5 cars of an item: nobody is an outlier
    growers = [r for r in doc["items"] if isinstance(r["growth_gm_per_1000h"], float)]
    drawn = {p.name for p in (tmp_path / "fig").glob("*.png")}
    assert drawn == ({"fleet_ranking.png", "fleet_growth.png"} if growers else {"fleet_ranking.png"})


def test_the_robust_z_needs_five_cars_and_a_mad_no_smaller_than_the_measurement():
    from carbody_monitor.fleet.maintenance import _robust_z

    assert not _robust_z(np.array([1.0, 1.0001, 50.0])).any()  # 3 cars: no z (it was 1100 before)
    z = _robust_z(np.array([4.0, 4.01, 3.99, 4.0, 6.0]), floor=0.5)
    assert z[-1] == pytest.approx(0.6745 * 2.0 / 0.5)  # the MAD (0.01) floored at the estimates' own 0.5


def _start_environment() -> dict[str, str]:
    """The environment this process's image started with: glibc's malloc and OpenBLAS read it then (in a forked
    worker, the fork server's), and what Dask's nanny puts in ``os.environ`` later changes neither."""
    with open("/proc/self/environ", "rb") as f:
        return dict(v.decode().partition("=")[::2] for v in f.read().split(b"\0") if v)


def _worker_state() -> tuple[dict[str, str], bool]:
    """A worker's start environment, and whether the analysis was imported before its first task."""
    return _start_environment(), "carbody_monitor.offline.analyze" in sys.modules


def _loop_intervals(dask_worker: Any) -> tuple[float, float, float]:
    """A worker's event-loop tick, system monitor and memory monitor periods (s), as its callbacks run them."""
    calls = dask_worker.periodic_callbacks
    return (calls["tick"].callback_time / 1e3, calls["monitor"].callback_time / 1e3,
            dask_worker.memory_manager.memory_monitor_interval)


def test_local_workers_start_with_their_environment_and_the_analysis_imported():
    """The fork server, started before Dask is imported, gives the workers the environment of worker_settings
    (one numerical thread; glibc's malloc thresholds) and the analysis already imported; their event loops
    wake at the intervals of EVENT_LOOP_INTERVALS, not Dask's defaults (20 ms, 500 ms, 100 ms)."""
    import cloudpickle
    import dask
    from dask.distributed import Client

    from carbody_monitor.fleet import run

    assert set(run.EVENT_LOOP_INTERVALS) <= set(run.worker_settings())
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import the tests
    run._start_forkserver()
    with dask.config.set(run.worker_settings()), run.local_cluster(2) as cluster, Client(cluster) as client:
        states = list(client.run(_worker_state).values())
        intervals = list(client.run(_loop_intervals).values())
    assert intervals == [(1.0, 2.0, 0.5)] * 2
    assert len(states) == 2
    for env, imported in states:
        assert {k: env.get(k) for k in run.worker_environment()} == run.worker_environment()
        assert env["OMP_NUM_THREADS"] == "1" and env["MALLOC_MMAP_THRESHOLD_"] == str(32 << 20) and imported


def _page_faults() -> int:
    """This process's minor page faults so far."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def test_a_worker_does_not_fault_its_memory_in_afresh_at_every_bag(fleet):
    """A worker runs its tasks in a thread, not its main thread: with glibc's default thresholds the memory of a
    bag went back to the system and was faulted in again at the next (917 page faults a bag of this archive's
    second pass); with worker_settings' thresholds ~110 (24 bags of bench_fleet's archive)."""
    import cloudpickle
    import dask
    from dask.distributed import Client

    from carbody_monitor.bag.discover import find_bags
    from carbody_monitor.fleet.rows import analyze_many
    from carbody_monitor.fleet.run import _start_forkserver, local_cluster, worker_settings

    _, archive, _, _, _ = fleet
    paths = [str(p) for p in find_bags(archive, [])]
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import the tests
    _start_forkserver()
    with dask.config.set(worker_settings()), local_cluster(1) as cluster, Client(cluster) as client:
        client.submit(analyze_many, paths, str(archive), pure=False).result(timeout=300)  # the first pass warms
        before = next(iter(client.run(_page_faults).values()))
        client.submit(analyze_many, paths, str(archive), pure=False).result(timeout=300)
        per_bag = (next(iter(client.run(_page_faults).values())) - before) / len(paths)
    assert len(paths) == CARS * DAYS and per_bag < 300, f"{per_bag:.0f} page faults a bag"


@pytest.mark.parametrize("bags,workers", [(280, 2), (280, 1), (24, 2), (7, 3), (1, 2), (0, 2), (1000, 8)])
def test_task_sizes_cover_every_bag_once_largest_first_and_end_in_single_bags(bags, workers):
    from carbody_monitor.fleet.run import task_sizes

    sizes = task_sizes(bags, workers)
    assert sum(sizes) == bags and all(s >= 1 for s in sizes)
    assert sizes == sorted(sizes, reverse=True)
    if bags:
        assert sizes[0] == math.ceil(bags / (4 * workers)) and sizes[-1] == 1
        # few tasks: about 4 per worker for every factor e of bags a worker has
        assert len(sizes) <= 4 * workers * (2 + math.log(max(bags / workers, 1)))
