"""Time synthesis: agreement with lsim, PSD against |H|²·S_t, unbalance amplitude, streaming continuity."""

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import trapezoid
from synthutil import steady_line_amplitudes

from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.frf import force_frf, track_frf
from carbody_monitor.model.synthesis import Synthesizer
from carbody_monitor.model.track import realise, temporal_psd
from carbody_monitor.model.vehicle import Equipment, TrackParams, VehicleParams

ITEM = Equipment(name="fan", mass_kg=980, x_m=1.0, f_mount_hz=7.1, xi_mount=0.1, rotor_hz=37.5, unbalance_gm=10.0)
OUTS = [carbody(0.0), carbody(1.0), equipment("fan")]


@pytest.fixture(scope="module")
def model():
    return assemble(VehicleParams(), [ITEM])


@pytest.fixture(scope="module")
def profile():
    return realise(TrackParams(), seed=11, n_points=1 << 20)


def test_matches_lsim_on_same_inputs(model, profile):
    syn = Synthesizer(model, OUTS, 2048.0, profile, speed_mps=83.3)
    n = 4096
    u = syn.next_inputs(n)
    y = syn.respond(u)
    ss = syn.ss
    _, yl, _ = signal.lsim((ss.A, ss.B, ss.C, ss.D), u.T, np.arange(n) / 2048.0, X0=syn._responder.x0)
    assert np.max(np.abs(yl.T - y)) < 1e-8 * np.max(np.abs(y))


def test_block_size_does_not_change_the_result(model, profile):
    a = Synthesizer(model, OUTS, 1024.0, profile, speed_mps=70.0)
    b = Synthesizer(model, OUTS, 1024.0, profile, speed_mps=70.0)
    ya = a.step(6000)
    yb = np.hstack([b.step(n) for n in (1, 999, 4096, 904)])
    # equal up to the rounding of the integrated position (cumulative sums split differently)
    np.testing.assert_allclose(yb, ya, rtol=0, atol=1e-9 * np.abs(ya).max())


def test_psd_of_long_series_equals_frf_squared_times_track_psd(profile):
    # Track only (no item unbalance); 20 min at 300 km/h. The Welch band power is compared
    # with the band integral of |H|²·S_t on a fine grid. A random-phase realisation over a
    # finite record scatters by a few per cent per band (seen: 1-7 % over seeds at 10 min).
    model = assemble(VehicleParams(), [ITEM.with_(unbalance_gm=0.0)])
    fs, v = 1024.0, 300 / 3.6
    syn = Synthesizer(model, OUTS[:2], fs, profile, speed_mps=v)
    syn.step(int(10 * fs))  # start-up transient
    y = syn.step(int(1200 * fs))
    f, p = signal.welch(y, fs=fs, nperseg=8192)
    df = f[1]
    for lo, hi in [(1, 4), (4, 8), (8, 12), (12, 20), (20, 30), (30, 40)]:
        sel = (f >= lo) & (f < hi)
        ff = np.linspace(f[sel][0] - df / 2, f[sel][-1] + df / 2, 20001)
        ref = trapezoid(np.abs(track_frf(model, OUTS[:2], ff, v)) ** 2 * temporal_psd(TrackParams(), ff, v), ff)
        ratio = p[:, sel].sum(axis=1) * df / ref
        np.testing.assert_allclose(ratio, 1.0, rtol=0.05, err_msg=f"band {lo}-{hi} Hz")


def test_unbalance_amplitude_equals_frf_times_u_omega_squared(model):
    amp = steady_line_amplitudes(model, OUTS, 37.5)
    expected = np.abs(force_frf(model, OUTS, "fan", [37.5])[:, 0]) * 0.010 * (2 * np.pi * 37.5) ** 2
    np.testing.assert_allclose(amp, expected, rtol=2e-3)


def test_live_changes_are_continuous(model, profile):
    fs = 2048.0
    syn = Synthesizer(model, OUTS, fs, profile, speed_mps=60.0)
    syn.step(int(5 * fs))
    a = syn.step(512)
    syn.set_speed(90.0)
    syn.set_unbalance("fan", 0.030)
    syn.set_rotor_frequency("fan", 40.0)
    b = syn.step(512)
    typical = np.max(np.abs(np.diff(a, axis=1)), axis=1)
    jump = np.abs(b[:, 0] - a[:, -1])
    assert np.all(jump <= 1.5 * typical)
    assert syn.speed == 90.0 and syn.rotors["fan"].f_hz == 40.0
    # the speed ramp integrated: the position advanced by the mean speed over the block
    pos0 = syn.position
    syn.step(2048)
    assert syn.position - pos0 == pytest.approx(90.0, rel=1e-12)


def test_bad_live_values_are_refused(model):
    from carbody_monitor.errors import ModelError

    syn = Synthesizer(model, OUTS, 2048.0, None)
    with pytest.raises(ModelError, match="allowed: >= 0"):
        syn.set_speed(-1.0)
    with pytest.raises(ModelError, match="no equipment item"):
        syn.set_unbalance("nope", 1.0)
