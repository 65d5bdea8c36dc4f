"""Time-domain synthesis of the accelerations, exact for the linear model, block by block.

The state space is diagonalised, ``A = V·Λ·V⁻¹``, into first-order modes
``η̇_i = λ_i·η_i + ũ_i(t)``. Each mode is discretised exactly for an input that is linear
between samples (first-order hold, the same assumption as :func:`scipy.signal.lsim`)::

    η[n] = e^{λh}·η[n−1] + g0·ũ[n−1] + g1·ũ[n]
    g0 = Φ1 − Φ2,  g1 = Φ2,  Φ1 = (e^{λh} − 1)/λ,  Φ2 = (e^{λh} − 1)/(λ²h) − 1/λ

and filtered with :func:`scipy.signal.lfilter`, whose final conditions carry the state to the
next block. Only one mode of each complex-conjugate pair is filtered (its conjugate gives the
complex-conjugate contribution), which halves the work. This is why it is written here rather
than calling ``lsim``: ``lsim`` re-discretises the full coupled system with a matrix exponential
per call and integrates it sample by sample in Python-level matrix products, which is far slower
for streaming hours of data (``bench/bench_model.py`` measures the ratio).

Inputs are made block by block from the train's position (integrated speed), a periodic track
profile and the integrated rotor phases, so speed, unbalance and rotor frequency can change
between blocks: they are ramped linearly over the next block and the response stays continuous.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from carbody_monitor.errors import ModelError
from carbody_monitor.model.assembly import Output, StructuralModel
from carbody_monitor.model.statespace import StateSpace, state_space
from carbody_monitor.model.track import TrackProfile

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


#: Relative peak gain below which a mode's contribution is rounding noise and it is not filtered.
NEGLIGIBLE_GAIN = 1e-10


@dataclasses.dataclass(frozen=True)
class ModalFilter:
    """Diagonalised, FOH-discretised state space (one mode per conjugate pair)."""

    ss: StateSpace
    fs: float
    lam: CArray  # retained eigenvalues
    a: CArray  # e^{λh}
    g0: CArray
    g1: CArray
    Bm: CArray  # V⁻¹B rows of the retained modes
    Cm: CArray  # C·V columns of the retained modes × weight (2 for a pair, 1 for real)
    Vinv: CArray


def modal_filter(ss: StateSpace, fs: float) -> ModalFilter:
    """Diagonalise and discretise ``ss`` at sample rate ``fs`` (Hz)."""
    lam_all, V = np.linalg.eig(ss.A)
    if np.linalg.cond(V) > 1e10:
        raise ModelError("state matrix is not diagonalisable to working precision (repeated modes?)")
    Vinv = np.linalg.inv(V)
    scale = np.maximum(np.abs(lam_all), 1e-300)
    upper = lam_all.imag > 1e-9 * scale
    real = np.abs(lam_all.imag) <= 1e-9 * scale
    keep = upper | real
    if 2 * int(upper.sum()) + int(real.sum()) != lam_all.size:
        raise ModelError("eigenvalues do not pair into conjugates")
    # Drop modes that the outputs cannot see or the inputs cannot excite (e.g. bogie pitch,
    # which the car body does not feel): their peak gain |c|·|b|/|Re λ| is at rounding level.
    gain = np.abs(ss.C @ V).max(axis=0) * np.abs(Vinv @ ss.B).max(axis=1) / np.maximum(np.abs(lam_all.real), 1e-300)
    keep &= gain > NEGLIGIBLE_GAIN * gain.max()
    weight = np.where(upper[keep], 2.0, 1.0)
    lam = lam_all[keep]
    h = 1.0 / fs
    em1 = np.expm1(lam * h)
    phi1 = em1 / lam
    phi2 = em1 / (lam**2 * h) - 1.0 / lam
    return ModalFilter(
        ss=ss,
        fs=fs,
        lam=lam,
        a=em1 + 1.0,
        g0=phi1 - phi2,
        g1=phi2,
        Bm=(Vinv @ ss.B)[keep],
        Cm=(ss.C @ V)[:, keep] * weight[None, :],
        Vinv=Vinv[keep],
    )


class ModalResponder:
    """Streams the response of a :class:`ModalFilter` to input blocks, carrying the state.

    Real modes (the overdamped bogie modes) are filtered in real arithmetic, the others in
    complex; blocks are processed in chunks of :attr:`CHUNK` samples so the modal signals stay
    in cache.
    """

    CHUNK = 16384

    def __init__(self, mf: ModalFilter, u0: Array) -> None:
        """Start at the static equilibrium of the constant input ``u0`` (shape (n_inputs,))."""
        self.mf = mf
        ss = mf.ss
        x0 = -np.linalg.solve(ss.A, ss.B @ u0)
        eta0 = mf.Vinv @ x0
        ut0 = mf.Bm @ u0
        zi = mf.a * eta0 + mf.g0 * ut0  # lfilter state before sample 0
        self.x0 = x0
        real = mf.lam.imag == 0
        self._real = np.flatnonzero(real)
        self._cplx = np.flatnonzero(~real)
        self._zi_r = zi[self._real].real.copy()
        self._zi_c = zi[self._cplx].copy()
        self._coef_r = [([mf.g1[i].real, mf.g0[i].real], [1.0, -mf.a[i].real]) for i in self._real]
        self._coef_c = [([mf.g1[i], mf.g0[i]], [1.0, -mf.a[i]]) for i in self._cplx]
        self._B_r = mf.Bm[self._real].real.copy()
        # (n_inputs, 2·n_complex) with real and imaginary parts interleaved, so that
        # ``u.T @ B`` is directly viewable as a complex (n, n_complex) array.
        bc = mf.Bm[self._cplx]
        self._B_c = np.empty((bc.shape[1], 2 * bc.shape[0]))
        self._B_c[:, 0::2] = bc.real.T
        self._B_c[:, 1::2] = bc.imag.T
        self._C_r = mf.Cm[:, self._real].real.copy()
        self._C_c = mf.Cm[:, self._cplx].copy()
        self._D = ss.D

    def respond(self, u: Array) -> Array:
        """Outputs (n_out, n) for inputs ``u`` (n_inputs, n)."""
        n = u.shape[1]
        y = np.empty((self._D.shape[0], n))
        for lo in range(0, n, self.CHUNK):
            y[:, lo : lo + self.CHUNK] = self._respond_chunk(u[:, lo : lo + self.CHUNK])
        return y

    def _respond_chunk(self, u: Array) -> Array:
        nc = len(self._cplx)
        y = self._D @ u
        if len(self._real):
            ur = self._B_r @ u
            for k, (b, a) in enumerate(self._coef_r):
                ur[k], zf = lfilter(b, a, ur[k], zi=self._zi_r[k : k + 1])
                self._zi_r[k] = zf[0]
            y += self._C_r @ ur
        if nc:
            uc = (u.T @ self._B_c).view(np.complex128)  # (n, n_complex)
            eta = np.empty((nc, u.shape[1]), dtype=np.complex128)
            for k, (b, a) in enumerate(self._coef_c):
                eta[k], zf = lfilter(b, a, uc[:, k], zi=self._zi_c[k : k + 1])
                self._zi_c[k] = zf[0]
            y += (self._C_c @ eta).real
        return y


@dataclasses.dataclass
class RotorState:
    """Live state of one item's excitation."""

    unbalance: float  # kg·m
    f_hz: float
    phase1: float  # rad, phase offset of 1×
    h2_ratio: float
    phase2: float  # rad, phase offset of 2×
    angle: float = 0.0  # integrated rotor angle, rad


class Synthesizer:
    """Block-by-block acceleration synthesis of one car.

    Parameters
    ----------
    model : StructuralModel
    outputs : sequence of Output
        What to compute (accelerations, m/s²).
    fs : float
        Sample rate, Hz.
    profile : TrackProfile or None
        Track realisation; None for no track input (a parked vehicle).
    speed_mps : float
        Initial speed, m/s.
    position_m : float
        Initial position of the leading wheelset along the profile, m.
    """

    def __init__(
        self,
        model: StructuralModel,
        outputs: Sequence[Output],
        fs: float,
        profile: TrackProfile | None,
        speed_mps: float = 0.0,
        position_m: float = 0.0,
    ) -> None:
        if fs <= 0:
            raise ModelError(f"fs = {fs:g} Hz (allowed: > 0)")
        self.model = model
        self.fs = float(fs)
        self.profile = profile
        self.speed = float(speed_mps)
        self.position = float(position_m)
        self.sample = 0
        self.rotors: dict[str, RotorState] = {}
        for e in model.items:
            fr = e.rotor_frequency
            self.rotors[e.name] = RotorState(
                unbalance=e.unbalance,
                f_hz=fr if fr is not None else 0.0,
                phase1=math.radians(e.phase_deg),
                h2_ratio=e.harmonic2_ratio,
                phase2=math.radians(e.harmonic2_phase_deg),
            )
        self._target_speed = self.speed
        self._target_unbalance = {k: r.unbalance for k, r in self.rotors.items()}
        self._target_f = {k: r.f_hz for k, r in self.rotors.items()}
        self.ss = state_space(model, outputs)
        self.mf = modal_filter(self.ss, self.fs)
        u0 = self._wheel_inputs(np.array([self.position]), np.array([self.speed]))
        u0 = np.vstack([u0, np.zeros((len(model.items), 1))])[:, 0]
        self._responder = ModalResponder(self.mf, u0)

    @property
    def time(self) -> float:
        """Simulated time of the next sample, s."""
        return self.sample / self.fs

    # live changes, effective (ramped) over the next block
    def set_speed(self, speed_mps: float) -> None:
        if not (math.isfinite(speed_mps) and speed_mps >= 0):
            raise ModelError(f"speed = {speed_mps!r} m/s (allowed: >= 0)")
        self._target_speed = float(speed_mps)

    def set_unbalance(self, item: str, unbalance_kgm: float) -> None:
        self._rotor(item)
        if not (math.isfinite(unbalance_kgm) and unbalance_kgm >= 0):
            raise ModelError(f"unbalance of {item} = {unbalance_kgm!r} kg*m (allowed: >= 0)")
        self._target_unbalance[item] = float(unbalance_kgm)

    def set_rotor_frequency(self, item: str, f_hz: float) -> None:
        self._rotor(item)
        if not (math.isfinite(f_hz) and f_hz >= 0):
            raise ModelError(f"rotor frequency of {item} = {f_hz!r} Hz (allowed: >= 0)")
        self._target_f[item] = float(f_hz)

    def _rotor(self, item: str) -> RotorState:
        if item not in self.rotors:
            raise ModelError(f"no equipment item {item!r} (items: {', '.join(self.rotors)})")
        return self.rotors[item]

    def _wheel_inputs(self, s: Array, v: Array) -> Array:
        n = s.size
        if self.profile is None:
            return np.zeros((8, n))
        u = np.empty((8, n))
        for a, d in enumerate(self.model.wheel_offsets_m):
            z, dz = self.profile.evaluate(s - d)
            u[a] = z
            u[4 + a] = v * dz
        return u

    def next_inputs(self, n: int) -> Array:
        """Input block (n_inputs, n) for the next ``n`` samples, advancing position and rotors.

        Sample k of the block is at time ``(sample + k)/fs``. Speed, unbalance and rotor
        frequency move linearly from their current values to their targets, reached at the
        first sample of the following block; position and rotor angle are their trapezoidal
        integrals, so nothing jumps.
        """
        if n <= 0:
            raise ModelError(f"block size = {n} (allowed: > 0)")
        dt = 1.0 / self.fs
        ramp = np.arange(n + 1) / n
        v = self.speed + (self._target_speed - self.speed) * ramp
        s = self.position + _integrate(v, dt)
        self.position, self.speed = float(s[-1]), self._target_speed
        u_w = self._wheel_inputs(s[:-1], v[:-1])
        forces = np.zeros((len(self.model.items), n))
        for j, (name, r) in enumerate(self.rotors.items()):
            unb = r.unbalance + (self._target_unbalance[name] - r.unbalance) * ramp
            f = r.f_hz + (self._target_f[name] - r.f_hz) * ramp
            angle = r.angle + _integrate(2 * np.pi * f, dt)
            if np.any(unb > 0):
                amp = unb[:-1] * (2 * np.pi * f[:-1]) ** 2
                forces[j] = amp * np.sin(angle[:-1] + r.phase1)
                if r.h2_ratio > 0:
                    forces[j] += r.h2_ratio * amp * np.sin(2 * angle[:-1] + r.phase2)
            r.angle = float(angle[-1] % (2 * np.pi))
            r.unbalance, r.f_hz = self._target_unbalance[name], self._target_f[name]
        self.sample += n
        return np.vstack([u_w, forces])

    def respond(self, u: Array) -> Array:
        """Response (n_out, n) to an input block made by :meth:`next_inputs`."""
        return self._responder.respond(u)

    def step(self, n: int) -> Array:
        """Accelerations (n_out, n), m/s², of the next ``n`` samples."""
        return self.respond(self.next_inputs(n))


def _integrate(rate: Array, dt: float) -> Array:
    """Cumulative trapezoidal integral of samples ``rate`` spaced ``dt``, starting at 0."""
    return np.concatenate([[0.0], np.cumsum((rate[:-1] + rate[1:]) * (0.5 * dt))])
