"""Maxwell dampers (a damper in series with a stiffness): the limit, an independent computation, the synthesis.

The reference is the same damper written with its internal node as an explicit degree of freedom (a
massless node between the series spring and the dashpot), solved as one larger linear system: no complex
stiffness, no elimination, so it checks the reduced element the model uses.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from synthutil import steady_line_amplitudes

from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.frf import force_frf, track_frf

F = np.array([1.0, 5.0, 10.0, 20.0, 37.5, 60.0])
V = 300 / 3.6


def _car(cfg, k1s=None, k2s=None):
    v = dataclasses.replace(cfg.vehicle, k1_series=k1s, k2_series=k2s)
    return assemble(v, cfg.equipment)


def test_a_stiff_series_spring_gives_todays_model(cfg):
    base = _car(cfg)
    stiff = _car(cfg, 1e13, 1e13)
    outs = [carbody(0.0), carbody(cfg.monitored_item.x_m), equipment(cfg.monitored)]
    np.testing.assert_allclose(track_frf(stiff, outs, F, V), track_frf(base, outs, F, V), rtol=1e-5)
    got, want = force_frf(stiff, outs, cfg.monitored, F), force_frf(base, outs, cfg.monitored, F)
    np.testing.assert_allclose(got, want, rtol=1e-5)


def test_the_element_is_a_dashpot_low_and_a_spring_high(cfg):
    d = _car(cfg, 5e6, 5e6).maxwell[0]
    w_lo, w_hi = 2 * np.pi * 0.01, 2 * np.pi * 1e4
    assert d.stiffness(np.array([w_lo]))[0] == pytest.approx(1j * w_lo * d.c, rel=1e-2)
    assert d.stiffness(np.array([w_hi]))[0] == pytest.approx(d.k_s, rel=1e-3)
    # |k(ω)| at the corner ω = k_s/c is k_s/√2, with a 45° phase
    k = d.stiffness(np.array([d.k_s / d.c]))[0]
    assert abs(k) == pytest.approx(d.k_s / np.sqrt(2)) and np.angle(k, deg=True) == pytest.approx(45.0)


def _augmented_frf(model, out_row, f, rhs_struct, rhs_wheel):
    """Solve with each damper's internal node as a DOF: spring k_s from g·q to y, dashpot c from y to w·z."""
    n, m = model.n_dof, len(model.maxwell)
    res = []
    for fk, bs, bw in zip(f, rhs_struct, rhs_wheel, strict=True):
        w = 2 * np.pi * fk
        Z = np.zeros((n + m, n + m), dtype=complex)
        Z[:n, :n] = model.K - w**2 * model.M + 1j * w * model.C
        b = np.zeros(n + m, dtype=complex)
        b[:n] = bs
        for j, d in enumerate(model.maxwell):
            i = n + j
            # spring k_s between g·q and y_j
            Z[:n, :n] += d.k_s * np.outer(d.g, d.g)
            Z[:n, i] -= d.k_s * d.g
            Z[i, :n] -= d.k_s * d.g
            Z[i, i] += d.k_s
            # dashpot c between y_j and the wheelset displacement w·z (known: moved to the right side)
            Z[i, i] += 1j * w * d.c
            b[i] += 1j * w * d.c * (d.w @ bw)
        x = np.linalg.solve(Z, b)
        res.append(-(w**2) * out_row @ x[:n])
    return np.array(res)


def test_the_reduced_element_matches_the_internal_node_written_out(cfg):
    model = _car(cfg, 3e6, 4e6)
    row = model.output_row(carbody(cfg.monitored_item.x_m))
    # a force on the item
    col = model.Bu[:, model.item_index(cfg.monitored)]
    ref = _augmented_frf(model, row, F, [col] * F.size, [np.zeros(4)] * F.size)
    np.testing.assert_allclose(force_frf(model, [carbody(cfg.monitored_item.x_m)], cfg.monitored, F)[0], ref, rtol=1e-9)
    # the track: all four wheelsets, delayed
    delays = [np.exp(-1j * 2 * np.pi * fk * model.wheel_offsets_m / V) for fk in F]
    rhs = [(model.Kw + 1j * 2 * np.pi * fk * model.Cw) @ dz for fk, dz in zip(F, delays, strict=True)]
    ref = _augmented_frf(model, row, F, rhs, delays)
    np.testing.assert_allclose(track_frf(model, [carbody(cfg.monitored_item.x_m)], F, V)[0], ref, rtol=1e-9)


def test_the_time_synthesis_follows_the_frf_with_maxwell_dampers(cfg):
    model = _car(cfg, 3e6, 4e6)
    out = [equipment(cfg.monitored), carbody(cfg.monitored_item.x_m)]
    amp = steady_line_amplitudes(model, out, 37.5)
    item = cfg.monitored_item
    force = item.unbalance * (2 * np.pi * 37.5) ** 2
    want = np.abs(force_frf(model, out, cfg.monitored, [37.5])[:, 0]) * force
    # the same 0.11 % first-order-hold error as without Maxwell dampers (sampled 37.5 Hz force at 2048 Hz)
    np.testing.assert_allclose(amp, want, rtol=3e-3)


def test_series_stiffness_cuts_the_high_frequency_track_band(cfg):
    """The fidelity hypothesis: a few MN/m in series cut the 35–40 Hz track response, leave low frequencies."""
    f = np.linspace(35, 40, 21)
    out = [carbody(0.0)]
    kv = np.abs(track_frf(_car(cfg), out, f, V)[0])
    mx = np.abs(track_frf(_car(cfg, 5e6, 5e6), out, f, V)[0])
    assert np.sqrt(np.mean(mx**2) / np.mean(kv**2)) < 0.5
    lo = np.array([0.8, 1.0])
    got, want = np.abs(track_frf(_car(cfg, 5e6, 5e6), out, lo, V)), np.abs(track_frf(_car(cfg), out, lo, V))
    np.testing.assert_allclose(got, want, rtol=0.2)
