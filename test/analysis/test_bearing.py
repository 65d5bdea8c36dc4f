"""Bearing defects from the envelope: the band from spectral kurtosis, the defect named, no false alarms."""

import math

import numpy as np
import pytest

from carbody_monitor.analysis.bearing import name_defect
from carbody_monitor.analysis.bearing_watch import BearingWatch
from carbody_monitor.analysis.detectors import BearingDetector, Observation
from carbody_monitor.analysis.envelope import kurtogram
from carbody_monitor.analysis.params import load_analysis_params
from carbody_monitor.model.bearing import BearingSpec
from carbody_monitor.sim.bearing_fault import BearingFault

FS = 12000.0
SHAFT = 29.95
SPEC = BearingSpec(elements=9, element_diameter_m=0.3126 * 0.0254, pitch_diameter_m=1.537 * 0.0254)
ORDERS = SPEC.defect_orders()
AMPLITUDE_10_DB = 0.035  #: impacts of this peak (m/s²) give about a 10 dB envelope line on this machine


class Machine:
    """A healthy machine at 12 kHz: shaft harmonics, a housing resonance rung by broadband (Gaussian) forcing,
    sensor noise — made here, not by the simulator the monitor was built with."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        from scipy import signal

        self.sos = signal.butter(4, [2500, 3500], btype="bandpass", fs=FS, output="sos")
        self.zi = signal.sosfilt_zi(self.sos) * 0.0
        self.signal = signal

    def block(self, n: int) -> np.ndarray:
        t = self.t + np.arange(n) / FS
        self.t += n / FS
        x = sum(a * np.sin(2 * np.pi * h * SHAFT * t) for h, a in ((1, 0.3), (2, 0.1), (3, 0.05)))
        rung, self.zi = self.signal.sosfilt(self.sos, self.rng.standard_normal(n), zi=self.zi)
        return x + 0.5 * rung + 0.05 * self.rng.standard_normal(n)


def envelope_line_db(x: np.ndarray, f_hz: float) -> float:
    """The defect line over its neighbours (dB) in one window's squared envelope spectrum of the resonance's
    band (3.7-4.7 kHz), computed here on its own (scipy's hilbert), not by the code under test."""
    from scipy.signal import hilbert

    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1 / FS)
    spec[(f < 3700) | (f > 4700)] = 0
    env = np.abs(hilbert(np.fft.irfft(spec, x.size))) ** 2
    ses = np.abs(np.fft.rfft((env - env.mean()) * np.hanning(x.size))) ** 2
    k0 = round(f_hz * x.size / FS)
    neigh = np.median(np.r_[ses[k0 - 40 : k0 - 10], ses[k0 + 10 : k0 + 40]])
    return 10 * math.log10(ses[k0 - 2 : k0 + 3].max() / neigh)


def watch(p=None):
    return BearingWatch("motor", "equipment", SPEC, p or load_analysis_params(), SHAFT)


def test_the_kurtogram_picks_the_band_the_impacts_ring():
    fault = BearingFault(FS, ORDERS["outer_race"] * SHAFT, 0.0, 4200.0, seed=3)
    x = Machine(1).block(60000) + fault.block(60000, 0.4)
    bands, best, _ = kurtogram(np.fft.rfft(x - x.mean()), FS)
    assert best == max(bands, key=lambda b: b.kurtosis)
    assert best.lo_hz <= 4200.0 <= best.hi_hz and best.kurtosis > 1.0
    healthy, _, _ = kurtogram(np.fft.rfft(Machine(2).block(60000)), FS)
    assert max(b.kurtosis for b in healthy) < 0.3  # Gaussian forcing: no impulsiveness anywhere


@pytest.mark.parametrize(
    ("defect", "modulation"),
    [("outer_race", 0.0), ("inner_race", SHAFT), ("rolling_element", ORDERS["cage"] * SHAFT)],
)
def test_each_defect_is_named_from_its_envelope_line_within_1_percent(defect, modulation):
    f_d = ORDERS[defect] * SHAFT * (2 if defect == "rolling_element" else 1)
    fault = BearingFault(FS, f_d, modulation, 4200.0, seed=5)
    m = Machine(4)
    w = watch()
    for k in range(6):  # 30 s
        w.feed(m.block(60000) + fault.block(60000, 0.6), k * 60000, FS, 0.0)
    ev = w.at(math.inf, SHAFT)
    assert ev is not None and ev.defect == defect, ev
    assert abs(ev.frequency_hz / f_d - 1) < 0.01


def test_a_defect_switched_on_with_a_10_db_envelope_line_is_named_within_two_minutes():
    p = load_analysis_params()
    m, w, det = Machine(7), watch(p), BearingDetector(p, ("equipment",))
    fault = BearingFault(FS, ORDERS["outer_race"] * SHAFT, 0.0, 4200.0, seed=8)
    on_at, named_at, line_db = 60.0, None, []
    n = int(FS * p.bearing_window_s)
    for k in range(int(300 / p.bearing_window_s)):
        t_end = (k + 1) * p.bearing_window_s
        x = m.block(n) + fault.block(n, AMPLITUDE_10_DB if t_end > on_at else 0.0)
        if t_end > on_at:
            line_db.append(envelope_line_db(x, ORDERS["outer_race"] * SHAFT))
        w.feed(x, k * n, FS, 0.0)
        v = det.update(Observation(t_end, "equipment", {}, None, None, bearing=w.at(t_end, SHAFT)))
        if v.level != "OK" and named_at is None:
            assert t_end > on_at, "named before the defect existed"
            named_at = t_end
    assert 7.0 <= float(np.median(line_db)) <= 13.0, line_db  # a line of about 10 dB
    assert named_at is not None and named_at - on_at <= 120.0, named_at


def test_an_hour_of_a_healthy_machine_names_no_defect():
    p = load_analysis_params()
    m, w, det = Machine(11), watch(p), BearingDetector(p, ("equipment",))
    n = int(FS * p.bearing_window_s)
    alarms, named = 0, 0
    for k in range(int(3600 / p.bearing_window_s)):
        t_end = (k + 1) * p.bearing_window_s
        w.feed(m.block(n), k * n, FS, 0.0)
        ev = w.at(t_end, SHAFT)
        named += ev is not None and ev.defect is not None
        alarms += det.update(Observation(t_end, "equipment", {}, None, None, bearing=ev)).level != "OK"
    assert alarms == 0 and named == 0


def test_the_defect_frequencies_searched_follow_the_shaft():
    ses = np.ones(5000)
    df = 0.2
    k = round(ORDERS["inner_race"] * 25.0 / df)
    ses[k] = ses[2 * k] = ses[k - round(25.0 / df)] = 400.0
    defect, line, _ = name_defect(ses, df, 25.0, ORDERS, 8, 0.015, 1e-4)
    assert defect == "inner_race" and abs(line.frequency_hz - ORDERS["inner_race"] * 25.0) < 0.3
    assert name_defect(ses, df, 30.0, ORDERS, 8, 0.015, 1e-4)[0] is None  # the same lines at another speed
