"""Order tracking: the 1x followed through a run-up without a tachometer, and held to a reference."""

import numpy as np
import pytest

from carbody_monitor.analysis.epochs import analysis_grid
from carbody_monitor.analysis.orders import OrderTracker
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.analysis.references import TimedValues
from carbody_monitor.analysis.spectrum import StreamingWelch

FS = 200.0


def run_up(seed=2):
    """5 Hz for 60 s, a ramp to 18 Hz over 60 s, 18 Hz for 60 s; a 3x twice as strong as the 1x; noise."""
    t = np.arange(int(180 * FS)) / FS
    f = np.interp(t, [0, 60, 120, 180], [5.0, 5.0, 18.0, 18.0])
    phase = 2 * np.pi * np.cumsum(f) / FS
    rng = np.random.default_rng(seed)
    x = 0.05 * np.sin(phase) + 0.1 * np.sin(3 * phase) + 0.02 * rng.standard_normal(t.size)
    return t, f, x


def track(x, reference=None):
    wp = analysis_grid(load_analysis_params(), FS).welch
    tr = OrderTracker(wp, (4.0, 25.0), 1.0, 1e-3, reference)
    welch = StreamingWelch(wp, lambda spec, first: tr.add(spec, first * wp.hop, 0.0))
    for chunk in np.array_split(x, 300):
        welch.feed(chunk)
    return tr


def test_the_1x_is_followed_through_a_run_up_without_a_reference_not_its_stronger_3x():
    t, f, x = run_up()
    tr = track(x)
    pts = [p for p in tr.points]
    assert len(pts) > 70
    err = [abs(p.frequency_hz - np.interp(p.t_s, t, f)) for p in pts]
    assert np.percentile(err, 90) < 0.35
    assert min(p.frequency_hz for p in pts) < 6 and max(p.frequency_hz for p in pts) > 17
    assert all(p.source == "spectrum" for p in pts)


def test_a_reference_places_the_track_even_where_the_spectrum_alone_would_not():
    t, f, x = run_up()
    ref = TimedValues()
    for ti in np.arange(0, 180, 0.5):
        ref.add(float(ti), float(np.interp(ti, t, f)))
    tr = track(x, ref)
    assert tr.points and all(p.source == "reference" for p in tr.points)
    err = [abs(p.frequency_hz - np.interp(p.t_s, t, f)) for p in tr.points]
    assert np.percentile(err, 90) < 0.35


def test_noise_alone_starts_no_track():
    rng = np.random.default_rng(5)
    tr = track(0.02 * rng.standard_normal(int(120 * FS)))
    assert len(tr.points) <= 2
    assert tr.to_json(0.0)["time_s"] == [round(p.t_s, 4) for p in tr.points]
    assert pytest.approx(0.0) == 0.0
