"""Streaming Welch PSD equals scipy.signal.welch on the same samples."""

import numpy as np
import pytest
from scipy.signal import welch

from carbody_monitor.analysis.fft import NUMPY_2
from carbody_monitor.analysis.spectrum import BATCH, StreamingWelch, WelchParams, enbw_bins, segment_periodograms
from carbody_monitor.analysis.windows import periodic_window


@pytest.mark.parametrize(
    ("nperseg", "noverlap", "window"), [(1024, 512, "hann"), (999, 333, "flattop"), (256, 0, "boxcar")]
)
def test_streaming_equals_welch_for_any_block_sizes(nperseg, noverlap, window):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(60_000) + 0.5 * np.sin(np.arange(60_000) * 0.3)
    p = WelchParams(2048.0, nperseg, noverlap, 6, window)
    sw = StreamingWelch(p)
    i = 0
    checked = 0
    for n in rng.integers(1, 3 * nperseg, 200):
        sw.feed(x[i : i + n])
        i += int(n)
        if i >= x.size:
            break
        if sw.n_segments:
            end = sw.end_sample()
            start = end - ((sw.n_segments - 1) * p.hop + p.nperseg)
            _, ref = welch(x[start:end], fs=2048.0, window=window, nperseg=nperseg, noverlap=noverlap)
            np.testing.assert_allclose(sw.psd(), ref, rtol=1e-10, atol=1e-12 * ref.max())
            checked += 1
    assert checked > 20


@pytest.mark.parametrize("n_averages", [3, BATCH, 2 * BATCH + 1])
def test_runs_of_many_segments_are_computed_in_batches_that_give_every_segment_once(n_averages):
    rng = np.random.default_rng(4)
    p = WelchParams(512.0, 256, 192, n_averages)
    x = rng.standard_normal(256 + 64 * (5 * BATCH + 2))  # 5 batches and 3 segments in one feed
    got: list[tuple[int, np.ndarray]] = []
    sw = StreamingWelch(p, lambda spec, first: got.append((first, spec.copy())))
    sw.feed(x[:100], defer=True)
    assert sw.feed(x[100:]) == 5 * BATCH + 3
    firsts = [f for f, _ in got]
    assert firsts == list(range(0, 5 * BATCH + 3, BATCH)) and all(s.shape[0] <= BATCH for _, s in got)
    ref: list[np.ndarray] = []
    segment_periodograms(x, p, sw.win, spectra=ref)
    np.testing.assert_array_equal(np.concatenate([s for _, s in got]), ref[0])
    start = sw.end_sample() - ((sw.n_segments - 1) * p.hop + p.nperseg)
    _, want = welch(x[start : sw.end_sample()], fs=512.0, nperseg=256, noverlap=192)
    np.testing.assert_allclose(sw.psd(), want, rtol=1e-10, atol=1e-12 * want.max())
    assert sw.pending_samples == x.size - sw.end_sample()


def test_a_long_run_fed_at_once_does_not_leave_its_buffer_grown():
    p = WelchParams(512.0, 256, 192, 4)
    sw = StreamingWelch(p)
    kept = sw._buf.size
    sw.feed(np.random.default_rng(2).standard_normal(100 * kept))
    assert sw._buf.size == kept and sw.pending_samples == 100 * kept - sw.end_sample()


def test_feeding_blocks_allocates_no_batch_sized_arrays():
    # the batches' arrays are kept (spectrum.BATCH): allocated anew, each was mapped and faulted in afresh
    import tracemalloc

    p = WelchParams(2048.0, 8192, 6144, 8)
    sw = StreamingWelch(p, lambda spec, first: None)
    x = np.random.default_rng(3).standard_normal(2048 * 60)
    for k in range(20):  # warm: the ring full, every array made
        sw.feed(x[k * 2048 : (k + 1) * 2048], defer=k % 8 != 7)
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for k in range(20, 60):
            sw.feed(x[k * 2048 : (k + 1) * 2048], defer=k % 8 != 7)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert sw.segments_total == (56 * 2048 - 8192) // 2048 + 1  # to the last block fed without defer
    # one batch's windowed segments alone are 8 x 8192 x 8 = 524,288 bytes; on numpy 1 scipy.fft's rfft (no out=)
    # allocates the batch's spectra and its own work
    spectra = BATCH * (8192 // 2 + 1) * 16
    assert peak < (64_000 if NUMPY_2 else 64_000 + 2 * spectra)


def _run(p, x, pieces, preview=None):
    """Feed ``x`` in ``pieces`` (sizes), each PSD and handed spectra recorded; ``preview(sw, fed)`` before each."""
    got: list[tuple[int, np.ndarray]] = []
    sw = StreamingWelch(p, lambda spec, first: got.append((first, spec.copy())))
    psds, fed = [], 0
    for n in pieces:
        if preview is not None:
            preview(sw, fed)
        sw.feed(x[fed : fed + n])
        fed += n
        psds.append(sw.psd())
    return psds, got, sw


def test_previewed_segments_are_the_fed_segments_bit_for_bit():
    """Segments transformed ahead (a batch) give every PSD and handed spectrum, at the same feed, that the
    segments transformed as they complete (one a feed) give; fed samples that differ from the previewed, or a
    reset, leave the answers those of what was fed."""
    p = WelchParams(512.0, 256, 128, 8)
    x = np.random.default_rng(6).standard_normal(128 * 30).astype(np.float32)
    pieces = [128] * 30  # a segment completed at every feed from the second: each one alone
    want_psd, want_spec, _ = _run(p, x, pieces)
    assert [s.shape[0] for _, s in want_spec] == [1] * 29
    batches: list[int] = []

    def ahead(sw, fed):  # the rest, as blocks of 128 (rows)
        sw.preview(x[fed:].reshape(-1, 128))
        batches.append(-1 if sw._ahead is None else sw._ahead.first)

    psd, spec, sw = _run(p, x, pieces, ahead)
    for a, b in zip(psd, want_psd, strict=True):
        np.testing.assert_array_equal(a, b)
    assert [f for f, _ in spec] == [f for f, _ in want_spec]
    np.testing.assert_array_equal(np.concatenate([s for _, s in spec]), np.concatenate([s for _, s in want_spec]))
    assert sorted(set(batches) - {-1}) == list(range(0, 29, BATCH))  # 8 segments at once, each transformed once

    y = x.copy()
    y[128 * 12 + 5] += 1e-3  # fed, not previewed: the previewed segments over it are dropped
    want_psd, _, _ = _run(p, y, pieces)
    psd, _, _ = _run(p, y, pieces, lambda sw, fed: sw.preview(x[fed:]))
    for a, b in zip(psd, want_psd, strict=True):
        np.testing.assert_array_equal(a, b)

    sw = StreamingWelch(p)
    sw.feed(x[:1000])
    sw.preview(x[1000:])
    sw.reset()
    sw.feed(x[1000:])
    ref = StreamingWelch(p)
    ref.feed(x[1000:])
    np.testing.assert_array_equal(sw.psd(), ref.psd())


def test_reset_forgets_and_counts():
    p = WelchParams(100.0, 64, 32, 4)
    sw = StreamingWelch(p)
    assert sw.feed(np.ones(64 + 32 * 5)) == 6
    assert sw.n_segments == 4 and sw.segments_total == 6
    sw.reset()
    assert sw.n_segments == 0 and np.all(sw.psd() == 0)


def test_hann_enbw_and_resolution():
    assert enbw_bins(periodic_window("hann", 4096)) == pytest.approx(1.5, rel=1e-6)
    p = WelchParams(2048.0, 8192, 4096, 8)
    assert p.resolution_hz == 0.25 and p.span_samples == 7 * 4096 + 8192


def test_bad_params_are_refused():
    with pytest.raises(ValueError, match="noverlap"):
        WelchParams(100.0, 64, 64, 2)
