"""A run of blocks fed at once (``ChannelInput.feed_blocks``) reports what feeding them one by one reports."""

from __future__ import annotations

import numpy as np
import pytest

from carbody_monitor.analysis.block_run import BlockChunk, clipped_rows
from carbody_monitor.analysis.health import is_clipped
from carbody_monitor.analysis.ingest import ChannelInput
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.spectrum import WelchParams


def _blocks(n: int, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.1, (k, n)) + 9.81
    flat = x.reshape(-1)
    a = flat.size // 3
    flat[a : a + 4096] = np.clip(flat[a : a + 4096], 9.7, 9.9)  # a saturated stretch
    return x


def _channel(fs: float) -> ChannelInput:
    p = load_analysis_params()
    return ChannelInput("floor", WelchParams(fs, 1024, 512, 8), p)


def _state(ch: ChannelInput) -> tuple:
    h = ch.health
    return (dict(h.counts), dict(h.last_time), dict(h.notes), h.received_samples, h.last_rx, h.flat, ch.rate_ref,
            ch.index, ch.last_seq, sum(b.size for b in ch._clip_buf), ch.stage.welch.segments_total)


def _recorded(ch: ChannelInput) -> list[tuple[str, float, int]]:
    """The reports ``ch``'s health will receive, as (kind, time, count), in the order made."""
    out: list[tuple[str, float, int]] = []
    report = ch.health.report

    def record(kind: str, now: float, n: int = 1) -> None:
        out.append((kind, now, n))
        report(kind, now, n)

    ch.health.report = record  # type: ignore[method-assign]
    return out


@pytest.mark.parametrize("n", [100, 256, 1024, 2048])
@pytest.mark.parametrize("rate_scale", [1.0, 1.2])  # 1.2: blocks arriving 20 % too fast (rate_mismatch)
@pytest.mark.parametrize("first_size", ["same", "other"])  # the first blocks of another size: held samples that
def test_a_run_reports_what_one_block_at_a_time_reports(n: int, rate_scale: float, first_size: str) -> None:
    fs, k = 1024.0, 600  # are no whole number of the run's blocks
    x = _blocks(n, k, seed=n)
    if first_size == "other":  # saturated in the first run too, after the group the held samples begin
        x[10:20] = np.clip(x[10:20], 9.7, 9.9)
    nows = (np.arange(k) + 1) * n / fs / rate_scale
    one, run = _channel(fs), _channel(fs)
    reported = {"one": _recorded(one), "run": _recorded(run)}  # every report with its time, not only each kind's last
    for j in range(3):  # both started the same way, the run one with samples held for clipping
        b = x[j] if first_size == "same" else x[j, : n // 3 + 1]
        one.feed_block(b, float(nows[j]), seq=j)
        run.feed_block(b, float(nows[j]), seq=j)
    for j in range(3, k):
        one.feed_block(x[j], float(nows[j]), seq=j)
    taken = 0
    for lo in range(3, k, 97):  # runs of 97 blocks
        hi = min(lo + 97, k)
        taken += run.feed_blocks(BlockChunk(x[lo:hi], nows[lo:hi], np.arange(lo, hi)))
    assert taken == k - 3
    assert _state(run) == _state(one)
    assert sorted(reported["run"]) == sorted(reported["one"])  # (a run reports its rate windows first)
    assert one.health.counts["clipped"] >= 1
    if first_size == "same":  # (shorter first blocks are fewer samples in the first rate window)
        assert (one.health.counts["rate_mismatch"] > 0) == (rate_scale != 1.0)
    np.testing.assert_array_equal(run.stage.welch.psd(), one.stage.welch.psd())


def test_clipped_rows_is_is_clipped_of_each_row() -> None:
    x = _blocks(1024, 60, seed=3)
    x[10, 100:110] = x[10].max()  # one long run at the top: not twice
    x[20] = 9.81  # a constant row: at both extremes everywhere, not clipped
    x[30, ::2] = x[30].max()  # half the samples at the top, in runs of one
    assert clipped_rows(x).tolist() == [is_clipped(r) for r in x]
    assert clipped_rows(x).any()


@pytest.mark.parametrize("n", [100, 256, 1024, 2048])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_chunk_fed_in_runs_reports_what_one_block_at_a_time_reports(n: int, seed: int) -> None:
    """A bag's chunk fed in runs of random length (one a report), its clipping judged on the chunk's grid of
    groups: a run that is refused (a gap, a nan) goes block by block, and the grid is set up again after it."""
    rng = np.random.default_rng(seed)
    fs, k = 1024.0, 700
    x = _blocks(n, k, seed=seed)
    for j in rng.choice(np.arange(5, k), 12, replace=False):  # short saturated stretches: groups clipped or not
        x[j, : n // 2] = np.clip(x[j, : n // 2], 9.78, 9.84)
    x[400, 3] = np.nan  # a refused run, fed block by block (the block dropped, the clock restarted)
    seqs = np.arange(k)
    seqs[500:] += 3  # a gap: a refused run, then runs after the restart
    nows = (np.arange(k) + 1) * n / fs * rng.uniform(0.97, 1.03)
    chunks = [(0, 230), (230, 610), (610, k)]  # the stream in three chunks
    one, run = _channel(fs), _channel(fs)
    reported = {"one": _recorded(one), "run": _recorded(run)}
    for j in range(k):
        one.feed_block(x[j], float(nows[j]), seq=int(seqs[j]))
    run.feed_block(x[0], float(nows[0]), seq=0)
    by_grid = 0
    for c0, c1 in chunks:
        chunk = BlockChunk(x[c0:c1], nows[c0:c1], seqs[c0:c1])
        lo = 1 if c0 == 0 else 0
        while lo < c1 - c0:
            hi = min(lo + int(rng.integers(1, 12)), c1 - c0)
            grid = chunk._grid is not None and chunk.next_row == lo
            taken = run.feed_blocks(chunk, lo, hi)
            by_grid += bool(taken and grid)
            for j in range(lo + taken, hi):  # as the chunk feed does with what a run does not take
                run.feed_block(x[c0 + j], float(nows[c0 + j]), seq=int(seqs[c0 + j]))
            lo = hi
    assert by_grid > 50  # most runs judged on the grid
    assert _state(run) == _state(one)
    assert sorted(reported["run"]) == sorted(reported["one"])
    counts = one.health.counts
    assert counts["clipped"] >= 1 and counts["nonfinite"] == 1 and counts["gap"] == 3  # (the gap: 3 missing)
    np.testing.assert_array_equal(run.stage.welch.psd(), one.stage.welch.psd())
