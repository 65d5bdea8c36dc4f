"""Frequency responses and exact RMS of the vertical model.

Acceleration FRFs come from the dynamic stiffness ``Z(ω) = K − ω²M + iωC``:
``A(ω) = −ω²·r·Z(ω)⁻¹·F(ω)`` for an output row ``r`` and a generalised force ``F``.
The track FRF is per metre of irregularity under the leading wheelset, the four wheelsets
seeing it delayed by ``d_a/v``. The unbalance FRF is per newton of the item's force.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from carbody_monitor.model.assembly import Output, StructuralModel, maxwell_stiffness
from carbody_monitor.model.track import temporal_psd
from carbody_monitor.model.vehicle import TrackParams

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


def _solve(model: StructuralModel, f_hz: Array, rhs: CArray) -> CArray:
    """Z(ω)⁻¹·rhs for each frequency; rhs has shape (n_f, n_dof, n_rhs).

    ``Z(ω) = K − ω²M + iωC + Σ k_j(ω)·g_j g_jᵀ`` with the Maxwell dampers' complex stiffnesses ``k_j(ω)``.
    """
    w = 2 * np.pi * f_hz
    dampers = ((d.stiffness(w), np.outer(d.g, d.g)[None]) for d in model.maxwell)
    Z = _dynamic_stiffness(model.K[None], model.M[None], model.C[None], w, dampers)
    return np.linalg.solve(Z, rhs)  # type: ignore[no-any-return,return-value]


def _dynamic_stiffness(K: Array, M: Array, C: Array, w: Array, dampers: Iterable[tuple[CArray, Array]]) -> CArray:
    """``K − ω²M + iωC + Σ k_j·G_j`` with ``ω`` along the first axis of ``w`` and the matrices stacked on it:
    one model at many frequencies (matrices (1, n, n), ``w`` (n_f,)) or many models at one (matrices
    (n_models, n, n), ``w`` (1,)); ``dampers`` gives each damper's complex stiffness on that axis and its
    ``g gᵀ``."""
    Z: CArray = (K - (w**2)[:, None, None] * M).astype(complex)
    Z += (1j * w)[:, None, None] * C
    for k, G in dampers:
        Z = Z + k[:, None, None] * G
    return Z


def _rows(model: StructuralModel, outputs: Sequence[Output]) -> Array:
    return np.array([model.output_row(o) for o in outputs]).reshape(len(outputs), model.n_dof)


def track_frf(model: StructuralModel, outputs: Sequence[Output], f_hz: ArrayLike, speed_mps: float) -> CArray:
    """Acceleration per metre of track irregularity, (m/s²)/m, shape (n_out, n_f).

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz.
    speed_mps : float
        Train speed, m/s (> 0).
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    w = 2 * np.pi * f
    if speed_mps <= 0:
        return np.zeros((len(outputs), f.size), dtype=complex)
    delay = np.exp(-1j * np.outer(w, model.wheel_offsets_m / speed_mps))  # (n_f, 4)
    gen = model.Kw[None] + (1j * w)[:, None, None] * model.Cw[None]  # (n_f, n_dof, 4)
    for d in model.maxwell:  # a primary Maxwell damper pushes with k_j(ω)·(w·z_w) at its wheelset
        gen = gen + d.stiffness(w)[:, None, None] * np.outer(d.g, d.w)[None]
    force = gen @ delay[:, :, None]  # (n_f, n_dof, 1)
    x = _solve(model, f, force)[:, :, 0]
    return -(w**2)[None, :] * (_rows(model, outputs) @ x.T)  # type: ignore[no-any-return]


def force_frf(model: StructuralModel, outputs: Sequence[Output], item: str, f_hz: ArrayLike) -> CArray:
    """Acceleration per newton of ``item``'s vertical force, (m/s²)/N, shape (n_out, n_f)."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    w = 2 * np.pi * f
    col = model.Bu[:, model.item_index(item)]
    rhs = np.broadcast_to(col[None, :, None], (f.size, model.n_dof, 1)).astype(complex)
    x = _solve(model, f, rhs)[:, :, 0]
    return -(w**2)[None, :] * (_rows(model, outputs) @ x.T)  # type: ignore[no-any-return]


@dataclasses.dataclass(frozen=True)
class ModelStack:
    """Variants of one car with the same structure (the estimator's parameter perturbations) as stacked arrays,
    for :func:`force_frf_stack`: ``K``, ``M``, ``C`` (n_models, n_dof, n_dof); each Maxwell damper's ``c``, ``k_s``
    (n_dampers, n_models) and ``g gᵀ`` (n_dampers, n_models, n_dof, n_dof)."""

    models: tuple[StructuralModel, ...]
    K: Array
    M: Array
    C: Array
    c: Array
    k_s: Array
    G: Array
    rows: dict[tuple[Output, ...], list[Array]] = dataclasses.field(default_factory=dict, compare=False)


def stack_models(models: Sequence[StructuralModel]) -> ModelStack | None:
    """The :class:`ModelStack` of ``models``; None when their sizes or dampers differ (or there are none)."""
    if not models or len({(m.n_dof, len(m.maxwell)) for m in models}) != 1:
        return None
    K, M, C = (np.stack([getattr(m, a) for m in models]) for a in ("K", "M", "C"))
    dampers = list(zip(*(m.maxwell for m in models), strict=True))  # per damper, its instance in each model
    n = models[0].n_dof
    c = np.array([[d.c for d in ds] for ds in dampers]).reshape(len(dampers), len(models))
    k_s = np.array([[d.k_s for d in ds] for ds in dampers]).reshape(c.shape)
    G = np.array([[np.outer(d.g, d.g) for d in ds] for ds in dampers]).reshape(*c.shape, n, n)
    return ModelStack(tuple(models), K, M, C, c, k_s, G)


def force_frf_stack(stack: ModelStack, outputs: Sequence[Output], item: str, f_hz: float) -> CArray:
    """:func:`force_frf` of each model of ``stack`` at one frequency, (m/s²)/N, shape (n_models, n_out).

    The dynamic stiffnesses are built as one stack (by :func:`force_frf`'s own :func:`_dynamic_stiffness`) and
    solved in one call: called model by model, numpy's cost per call on 10 × 10 matrices made 0.2 ms a model.
    LAPACK solves each matrix of the stack alone, so the values are the same bits (``test_frf``).
    """
    w = 2 * np.pi * np.array([f_hz], dtype=float)  # (1,): the same array operations as force_frf's
    dampers = ((maxwell_stiffness(w, c, k_s), G) for c, k_s, G in zip(stack.c, stack.k_s, stack.G, strict=True))
    Z = _dynamic_stiffness(stack.K, stack.M, stack.C, w, dampers)
    rhs = np.stack([m.Bu[:, m.item_index(item)] for m in stack.models])[:, :, None].astype(complex)
    x = np.linalg.solve(Z, rhs)[:, :, 0]  # (n_models, n_dof); row i's transpose below is force_frf's x.T
    if (rows := stack.rows.get(key := tuple(outputs))) is None:
        rows = stack.rows[key] = [_rows(m, outputs) for m in stack.models]
    return np.array([(-(w**2)[None, :] * (r @ x[i : i + 1].T))[:, 0] for i, r in enumerate(rows)])


@dataclasses.dataclass(frozen=True)
class Line:
    """A harmonic force of an item: amplitude ``force_n`` (N, peak) at ``f_hz``, phase ``phase_rad``."""

    item: str
    f_hz: float
    force_n: float
    phase_rad: float = 0.0


def unbalance_lines(model: StructuralModel) -> list[Line]:
    """The 1× (and configured 2×) unbalance force lines of every rotating item: U·Ω²."""
    lines = []
    for e in model.items:
        fr = e.rotor_frequency
        if fr is None or e.unbalance <= 0:
            continue
        big_f = e.unbalance * (2 * math.pi * fr) ** 2
        lines.append(Line(e.name, fr, big_f, math.radians(e.phase_deg)))
        if e.harmonic2_ratio > 0:
            lines.append(Line(e.name, 2 * fr, e.harmonic2_ratio * big_f, math.radians(e.harmonic2_phase_deg)))
    return lines


def line_amplitudes(model: StructuralModel, outputs: Sequence[Output], lines: Sequence[Line]) -> CArray:
    """Complex acceleration amplitude (peak, m/s²) of each output for each line, (n_out, n_lines)."""
    out = np.zeros((len(outputs), len(lines)), dtype=complex)
    for k, ln in enumerate(lines):
        h = force_frf(model, outputs, ln.item, [ln.f_hz])[:, 0]
        out[:, k] = h * ln.force_n * np.exp(1j * ln.phase_rad)
    return out


def frequency_grid(
    speed_mps: float, track: TrackParams, f_max: float, df: float = 0.005, f_min: float = 0.0, rel: float = 4e-3
) -> Array:
    """Integration grid (Hz) covering the track band at ``speed_mps``, within ``[f_min, f_max]``.

    Linear with step ``df`` up to ``df/rel`` (1.25 Hz), geometric with relative step ``rel`` above:
    a resonance of damping ratio ζ is ``2ζf`` wide, so the points per half-power band (10 for the
    car body's ζ = 0.02) do not depend on its frequency, while a linear grid reaching the 0.5 m
    wavelengths at 350 km/h (194 Hz) would need 39,000 points (this one: 1,500). The RMS agrees
    with 1 mHz linear steps to 1e-4 (test_frf: 2e-6 over the whole band, 3e-5 in 35–40 Hz). Both band
    edges are grid points.
    """
    lo = max(speed_mps / track.wavelength_max_m, f_min)
    hi = min(speed_mps / track.shortest_m, f_max)
    if hi <= lo:
        return np.zeros(0)
    knee = df / rel
    parts = []
    if lo < knee:
        top = min(hi, knee)
        parts.append(np.linspace(lo, top, max(math.ceil((top - lo) / df) + 1, 2)))
    if hi > knee:
        start = max(lo, knee)
        n = max(math.ceil(math.log(hi / start) / math.log1p(rel)) + 1, 2)
        parts.append(np.geomspace(start, hi, n)[1 if parts else 0 :])
    return np.concatenate(parts)


@dataclasses.dataclass(frozen=True)
class RmsResult:
    """RMS accelerations (m/s²) of each output: track part, unbalance-line part and total."""

    outputs: tuple[Output, ...]
    track: Array
    lines: Array

    @property
    def total(self) -> Array:
        return np.sqrt(self.track**2 + self.lines**2)  # type: ignore[no-any-return]


def rms_response(
    model: StructuralModel,
    outputs: Sequence[Output],
    track: TrackParams,
    speed_mps: float,
    band_hz: tuple[float, float] | None = None,
    f_max: float = 500.0,
    df: float = 0.005,
    weighting: Callable[[Array], Array] | None = None,
) -> RmsResult:
    """Exact RMS acceleration from the track PSD plus the unbalance lines.

    ``σ² = ∫ |H_track(f)|²·S_t(f) df + Σ_lines |A_line|²/2``, the integral by the trapezoidal
    rule on :func:`frequency_grid` over the track band (and ``band_hz`` if given). Lines
    at the same frequency are added as phasors, others in power. ``weighting`` (a frequency
    weighting's gain, e.g. ISO 2631-1 Wk) multiplies the PSD and the lines by its square.
    """
    lo, hi = band_hz if band_hz is not None else (0.0, math.inf)
    f = frequency_grid(speed_mps, track, min(f_max, hi), df, f_min=lo) if speed_mps > 0 else np.zeros(0)
    if f.size >= 2:
        h = track_frf(model, outputs, f, speed_mps)
        psd = np.abs(h) ** 2 * temporal_psd(track, f, speed_mps)[None, :]
        if weighting is not None:
            psd = psd * (np.asarray(weighting(f)) ** 2)[None, :]
        from scipy.integrate import trapezoid  # here: np.trapezoid needs numpy 2 (Jazzy has 1.26); see track.band_rms

        tr = np.sqrt(trapezoid(psd, f, axis=1))
    else:
        tr = np.zeros(len(outputs))
    lines = [ln for ln in unbalance_lines(model) if lo <= ln.f_hz <= hi]
    amps = line_amplitudes(model, outputs, lines)
    power = np.zeros(len(outputs))
    for fr in sorted({ln.f_hz for ln in lines}):
        idx = [k for k, ln in enumerate(lines) if ln.f_hz == fr]
        gain2 = float(np.asarray(weighting(np.array([fr])))[0]) ** 2 if weighting is not None else 1.0
        power += gain2 * np.abs(amps[:, idx].sum(axis=1)) ** 2 / 2
    return RmsResult(outputs=tuple(outputs), track=np.asarray(tr), lines=np.sqrt(power))
