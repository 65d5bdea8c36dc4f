"""The rate and the sample positions come from the stamps: a line fit, not the median interval."""

import numpy as np
import pytest

from carbody_monitor.analysis.timebase import RateError, SampleClock, fit_rate


def logger_stamps(rate_hz, n, seed=3, jitter_s=0.0015, dropouts=()):
    """A phone logger's clock: true rate ``rate_hz``, delivery jitter, stamps rounded down to whole ms."""
    rng = np.random.default_rng(seed)
    k = np.delete(np.arange(n + sum(d for _, d in dropouts)), [i for at, d in dropouts for i in range(at, at + d)])
    t = k / rate_hz + np.abs(rng.normal(0.0, jitter_s, k.size))
    return np.floor(t * 1000) / 1000


def test_the_washer_like_clock_is_203_4_hz_where_the_median_interval_says_200():
    t = logger_stamps(203.43, 100_000)
    assert 1 / np.median(np.diff(t)) == pytest.approx(200.0, abs=1e-6)  # the naive reading
    fit = fit_rate(t)
    assert fit.rate_hz == pytest.approx(203.43, rel=5e-4)
    assert fit.repeated == np.count_nonzero(np.diff(t) == 0) > 50  # whole-ms stamps repeat: counted
    assert fit.jitter_s < 0.005


def test_dropouts_do_not_bias_the_rate_and_are_counted():
    t = logger_stamps(500.0, 20_000, jitter_s=0.0002, dropouts=((5000, 3), (12000, 50)))
    fit = fit_rate(t)
    assert fit.rate_hz == pytest.approx(500.0, rel=1e-4)
    assert fit.dropped == 53


def test_the_sample_clock_places_every_sample_and_finds_the_holes():
    t = logger_stamps(200.0, 6000, jitter_s=0.0005, dropouts=((1000, 1), (3000, 7)))
    clock = SampleClock(200.0, max_gap_s=60.0)
    idx = clock.place_all(t)
    assert idx.size == t.size and np.all(np.diff(idx) >= 1)
    assert idx[-1] - idx[0] + 1 == t.size + 8  # the 8 missing samples are holes in the count
    assert clock.counts.dropped == 8


def test_stamps_that_give_no_rate_are_a_rate_error():
    with pytest.raises(RateError):
        fit_rate(np.full(100, 5.0))
    with pytest.raises(RateError):
        fit_rate(np.array([1.0]))


@pytest.mark.parametrize("loss", [0.1, 0.3, 0.45])
def test_random_and_burst_losses_of_a_best_effort_stream_do_not_bias_the_rate(loss):
    rng = np.random.default_rng(11)
    t = 2000 + np.arange(1500) / 497.0 + np.abs(rng.normal(0, 2e-4, 1500))
    assert fit_rate(t[rng.random(t.size) > loss]).rate_hz == pytest.approx(497.0, rel=1e-4)
    burst = np.ones(t.size, bool)
    burst[300:600] = False
    fit = fit_rate(t[burst])
    assert fit.rate_hz == pytest.approx(497.0, rel=1e-4) and fit.dropped == 300


def _reference_placement(t: np.ndarray, fs: float, max_gap_s: float = 60.0) -> tuple[np.ndarray, int, int, int]:
    """The sample clock of the module doc, sample by sample over the whole record: chunks of CHUNK from the start
    (and after each hole), the lower envelope followed chunk by chunk, a hole where the look-ahead minimum of the
    lead exceeds half a period. (clock index of each sample, dropouts, dropped, jumps)."""
    from carbody_monitor.analysis.timebase import CHUNK, LOOKAHEAD_S, MIN_LOOKAHEAD

    period, w = 1.0 / fs, max(MIN_LOOKAHEAD, round(LOOKAHEAD_S * fs))
    idx = np.empty(t.size, np.int64)
    nxt, t_ref, phase, pos = 0, None, 0.0, 0
    drops = dropped = jumps = 0
    while pos < t.size:
        if t_ref is None:
            t_ref, phase = t[pos] - nxt * period, 0.0
        i = pos
        while i < min(pos + CHUNK, t.size):
            low = min(t[k] - (t_ref + (nxt + k - pos) * period) for k in range(i, min(i + w, t.size))) - phase
            if low > 0.5 * period:
                break
            i += 1
        j = i - pos
        leads = [min(t[k] - (t_ref + (nxt + k - pos) * period) for k in range(q, min(q + w, t.size))) - phase
                 for q in range(pos, pos + j)]
        idx[pos : pos + j] = nxt + np.arange(j)
        if j:
            phase += min(leads)
        nxt += j
        pos += j
        if j < CHUNK and pos < t.size:  # a hole before sample pos
            lead = min(t[k] - (t_ref + (nxt + k - pos) * period) for k in range(pos, min(pos + w, t.size))) - phase
            if lead > max_gap_s:
                jumps += 1
                t_ref = None
            else:
                d = max(1, round(lead * fs))
                drops, dropped, nxt = drops + 1, dropped + d, nxt + d
    return idx, drops, dropped, jumps


@pytest.mark.parametrize("case", ["jitter", "holes", "jump"])
def test_the_sample_clock_places_as_the_step_by_step_rule_whatever_the_batches(case):
    rng = np.random.default_rng({"jitter": 1, "holes": 2, "jump": 3}[case])
    fs = 512.0
    t = np.arange(3000) / fs + rng.exponential(0.3 / fs, 3000)
    if case == "holes":
        t = np.delete(t, [700, 701, 702, 1900])
    if case == "jump":
        t[2000:] += 100.0
    want, drops, dropped, jumps = _reference_placement(t, fs)
    for batch in (1, 64, 999, t.size):
        clock = SampleClock(fs)
        runs = []
        for lo in range(0, t.size, batch):
            runs += clock.push(t[lo : lo + batch], np.arange(lo, min(lo + batch, t.size), dtype=float))
        runs += clock.flush()
        got = np.empty(t.size, np.int64)
        for r in runs:
            got[r.x.astype(np.int64)] = r.first + np.arange(r.x.size)
            assert r.x.size % r.steps == 0
        first_of_jump = [int(r.x[0]) for r in runs if r.jump]
        assert np.array_equal(got, want)
        c = clock.counts
        assert (c.dropouts, c.dropped, c.jumps) == (drops, dropped, jumps), batch
        assert first_of_jump == ([2000] if case == "jump" else [])
