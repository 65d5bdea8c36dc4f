"""Mount health: the mount's operational transmissibility from the floor and equipment accelerometers.

Under track excitation the car body moves the mount's base; the floor sensor above the item measures that
base motion ``z̈`` and the equipment sensor the item's ``ÿ``. Between them sits only the mount, so away from
the rotor's own lines the measured ratio is the single-degree-of-freedom base transmissibility

    T(f) = a · (1 + 2iξr) / (1 − r² + 2iξr),   r = f / f_e,

with ``a`` the ratio of the two sensors' sensitivities (1 when both are right). ``H1 = S_zy / S_zz`` (Bendat &
Piersol, *Random Data*, 4th ed., 9.1: unbiased by noise on the equipment channel) is averaged over
overlapping segments; ``f_e``, ``ξ`` and ``a`` are fitted to it by weighted least squares, each bin weighted
by the inverse of its variance ``(1 − γ²)/(2 n γ²)·|H|²`` (ibid. 9.3), the rotor lines and their harmonics
left out. The fit's covariance gives the standard uncertainties.

A mount is judged against its own learned baseline (rubber hardening raises ``f_e``, a cracked or broken
mount lowers it) and against the configured frequency within the tolerances; its state is its own, apart
from the unbalance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.analysis.lm_fit import levenberg_marquardt
from carbody_monitor.contract import ERROR, OK, WARN

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
FIT_BAND = (0.4, 2.5)  #: the fit's band, in multiples of the configured mount frequency
WAITING_MAX = 64  #: unpaired segments kept per channel (about 2 min at 8192/4096 and 2048 Hz)


class Transmissibility:
    """Cross-spectral average of a base (floor) and an item (equipment) channel from their Welch segments.

    The segments' complex spectra come from the channels' own streaming Welch (:class:`StreamingWelch`
    passes them on), keyed by the data-clock sample where each segment starts, so no FFT is computed twice
    and a gap on one channel only pairs what is truly simultaneous. The last ``n_averages`` pairs' auto- and
    cross-spectra are kept in rings and summed when an estimate is asked for (a fit every few epochs): a
    running sum updated at every pair cost more, and its value depended on the order of its additions.

    ``band_hz`` (lo, hi): only the bins of ``f`` in it are kept and estimated (a fit around the mount looks at
    a few hundred of the segments' thousands of bins); default the whole of ``f``.
    """

    def __init__(self, f: Array, n_averages: int, hop: int, band_hz: tuple[float, float] | None = None) -> None:
        lo, hi = (0, f.size) if band_hz is None else (
            int(np.searchsorted(f, band_hz[0], "left")), int(np.searchsorted(f, band_hz[1], "right")))
        self._bins = slice(lo, hi)
        self.f = f[self._bins]
        self.hop = hop
        self._cap = n_averages
        self._waiting: dict[str, dict[int, CArray]] = {"base": {}, "item": {}}
        self._pxx, self._pyy = np.zeros((n_averages, self.f.size)), np.zeros((n_averages, self.f.size))
        self._pxy = np.zeros((n_averages, self.f.size), complex)
        self.segments_total = 0

    def add(self, role: str, spectra: CArray, first_start: int) -> None:
        """Segments of one channel (``role`` "base" or "item"), the first starting at sample ``first_start``."""
        mine, other = self._waiting[role], self._waiting["item" if role == "base" else "base"]
        xs, ys = [], []
        for i, spec in enumerate(spectra[:, self._bins]):
            key = first_start + i * self.hop
            if key in other:
                o = other.pop(key)
                x, y = (spec, o) if role == "base" else (o, spec)
                xs.append(x)
                ys.append(y)
            else:
                mine[key] = spec.copy()  # the band alone, not a view holding the whole batch of segments
        if xs:
            self._add_pairs(np.array(xs[-self._cap :]), np.array(ys[-self._cap :]), len(xs))
        for d in (mine, other):  # a channel far behind the other (or stopped): keep a bounded backlog
            while len(d) > WAITING_MAX:
                del d[min(d)]

    def _add_pairs(self, x: CArray, y: CArray, count: int) -> None:
        """The newest pairs of ``count`` (rows of ``x`` and ``y``, the last ones), into the rings in order."""
        rows = (self.segments_total + count - x.shape[0] + np.arange(x.shape[0])) % self._cap
        self._pxx[rows] = x.real**2 + x.imag**2
        self._pyy[rows] = y.real**2 + y.imag**2
        self._pxy[rows] = np.conj(x) * y
        self.segments_total += count

    @property
    def n(self) -> int:
        return min(self.segments_total, self._cap)

    @property
    def capacity(self) -> int:
        return self._cap

    def estimate(self) -> tuple[Array, CArray, Array]:
        """(f, H1, coherence γ²) of the pairs averaged, at the kept bins' frequencies."""
        n = self.n
        sxx, syy, sxy = self._pxx[:n].sum(axis=0), self._pyy[:n].sum(axis=0), self._pxy[:n].sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = np.where(sxx > 0, sxy / sxx, 0)
            coh = np.where((sxx > 0) & (syy > 0), np.abs(sxy) ** 2 / (sxx * syy), 0)
        return self.f, np.asarray(h1, complex), np.asarray(np.real(coh), float)


def sdof_transmissibility(f: Array, fe: float, xi: float, gain: float = 1.0) -> CArray:
    """``a·(1 + 2iξr)/(1 − r² + 2iξr)``, r = f/fe."""
    r = np.asarray(f, float) / fe
    return np.asarray(gain * (1 + 2j * xi * r) / (1 - r**2 + 2j * xi * r), complex)


def sdof_jacobian(f: Array, fe: float, xi: float, gain: float = 1.0) -> CArray:
    """∂T/∂(ln fe, ξ, a) of :func:`sdof_transmissibility`, rows in that order, (3, f.size)."""
    r = np.asarray(f, float) / fe
    num, den = 1 + 2j * xi * r, 1 - r**2 + 2j * xi * r
    d_dr = gain * (2j * xi * den - num * (2j * xi - 2 * r)) / den**2  # ∂r/∂ln fe = −r
    return np.stack([-r * d_dr, -2j * gain * r**3 / den**2, num / den])


@dataclasses.dataclass(frozen=True)
class MountFit:
    frequency_hz: float
    damping: float
    gain: float  # the sensors' sensitivity ratio the fit found
    frequency_rel_std: float
    damping_std: float
    segments: int


def fit_mount(
    f: Array, h1: CArray, coh: Array, n: int, f_nominal: float, xi_nominal: float, lines_hz: list[float]
) -> MountFit | None:
    """Fit the SDOF transmissibility around ``f_nominal`` (:data:`FIT_BAND`), the ``lines_hz`` masked ±1 Hz."""
    sel = (f >= FIT_BAND[0] * f_nominal) & (f <= FIT_BAND[1] * f_nominal) & (coh > 0.05) & (coh < 0.9999)
    for line in lines_hz:
        sel &= np.abs(f - line) > 1.0
    if np.count_nonzero(sel) < 8 or n < 4:
        return None
    ff, hh, cc = f[sel], h1[sel], coh[sel]
    var = (1 - cc) / (2 * n * cc) * np.abs(hh) ** 2  # variance of H1, per part (real, imaginary)
    wgt = 1 / np.sqrt(np.maximum(var, 1e-30))

    def resid(p: Array) -> Array:
        d = (hh - sdof_transmissibility(ff, math.exp(p[0]), p[1], p[2])) * wgt
        return np.concatenate([d.real, d.imag])

    def jac(p: Array) -> Array:  # analytic: the 2-point estimate took a third of the fit
        d = sdof_jacobian(ff, math.exp(p[0]), p[1], p[2]) * -wgt
        return np.concatenate([d.real, d.imag], axis=1).T

    x0 = [math.log(f_nominal), max(xi_nominal, 0.02), 1.0]
    lower, upper = [math.log(0.3 * f_nominal), 1e-3, 0.5], [math.log(3 * f_nominal), 0.9, 2.0]
    try:
        # Levenberg–Marquardt first, without bounds (see lm_fit: no scipy.optimize at start-up): a minimum it
        # finds inside the bounds is the bounded problem's; one outside, or none, is left to scipy's
        # trust-region solver with the bounds
        sol = levenberg_marquardt(resid, jac, x0)
        inside = sol.success and all(lo < v < hi for lo, v, hi in zip(lower, sol.x, upper, strict=True))
        if not inside:
            from scipy.optimize import least_squares  # here: only a fit pressed against a bound needs it

            sol = least_squares(resid, x0=x0, jac=jac, bounds=(lower, upper))
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not sol.success:
        return None
    dof = max(sol.fun.size - 3, 1)
    s2 = float(np.sum(sol.fun**2)) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * max(s2, 1.0)
    except np.linalg.LinAlgError:
        return None
    return MountFit(
        math.exp(sol.x[0]), float(sol.x[1]), float(sol.x[2]), math.sqrt(max(cov[0, 0], 0.0)),
        math.sqrt(max(cov[1, 1], 0.0)), n,
    )


class MountWatch:
    """The state of one item's mount: identified frequency against its learned baseline and the configuration.

    WARN when the frequency has moved from the baseline by more than ``change`` (and 3 standard uncertainties):
    rubber hardening (up) or softening/cracking (down); ERROR beyond ``broken`` (a broken mount). Before the
    baseline is learned, WARN when the frequency is outside the configured tolerance band.
    """

    def __init__(
        self, f_nominal: float, tolerance_rel: float, baseline_s: float, change: float, broken: float
    ) -> None:
        self.f_nominal = f_nominal
        self.tolerance_rel = tolerance_rel
        self.baseline_s = baseline_s
        self.change, self.broken = change, broken
        self.fits: list[tuple[float, MountFit]] = []
        self.baseline_hz: float | None = None
        self.t0: float | None = None
        self.status = OK
        self.message = "mount: not identified yet"
        self.last: MountFit | None = None

    def retune(self, change: float, broken: float) -> None:
        self.change, self.broken = change, broken

    def update(self, t: float, fit: MountFit | None) -> None:
        if fit is None:
            return
        self.last = fit
        if self.t0 is None:
            self.t0 = t
        if self.baseline_hz is None:
            self.fits.append((t, fit))
            if t - self.t0 >= self.baseline_s and len(self.fits) >= 3:
                # the baseline: median of the identifications of the learning period (robust to one bad fit)
                self.baseline_hz = float(np.median([x.frequency_hz for _, x in self.fits]))
        f, u = fit.frequency_hz, fit.frequency_rel_std
        if self.baseline_hz is None:
            dev = f / self.f_nominal - 1
            out = abs(dev) > 3 * self.tolerance_rel + 3 * u
            self.status = WARN if out else OK
            word = "outside" if out else "within"
            self.message = (
                f"mount {f:.2f} Hz (xi {fit.damping:.3f}), {dev:+.0%} from the configured {self.f_nominal:.2f} Hz, "
                f"{word} tolerance; learning its baseline"
            )
            return
        dev = f / self.baseline_hz - 1
        margin = max(self.change, 3 * u)
        if abs(dev) > self.broken:
            self.status, what = ERROR, "broken mount?"
        elif abs(dev) > margin:
            self.status, what = WARN, "hardening" if dev > 0 else "softening or cracked"
        else:
            self.status, what = OK, "steady"
        self.message = (
            f"mount {f:.2f} Hz (xi {fit.damping:.3f}), {dev:+.1%} from its baseline {self.baseline_hz:.2f} Hz: {what}"
        )

    def to_json(self) -> dict[str, object]:
        fit = self.last
        return {
            "status": self.status,
            "message": self.message,
            "frequency_hz": fit.frequency_hz if fit else math.nan,
            "frequency_rel_std": fit.frequency_rel_std if fit else math.nan,
            "damping": fit.damping if fit else math.nan,
            "sensor_ratio": fit.gain if fit else math.nan,
            "baseline_hz": self.baseline_hz if self.baseline_hz is not None else math.nan,
            "configured_hz": self.f_nominal,
        }


class MountTracker:
    """The monitored item's mount inside the monitor: its segment pairs, its fits, its watch.

    Fitted every ``refit_hops`` hops of the data clock (counted on the clock, not on this monitor's own
    segments), so every path that holds the same segment pairs fits them at the same epochs.
    """

    def __init__(
        self, f: Array, n_averages: int, hop: int, span: int, f_nominal: float, xi_nominal: float,
        tolerance_rel: float, baseline_s: float, change: float, broken: float, refit_hops: int = 16,
    ) -> None:
        self.pairs = Transmissibility(f, n_averages, hop, (FIT_BAND[0] * f_nominal, FIT_BAND[1] * f_nominal))
        self.watch = MountWatch(f_nominal, tolerance_rel, baseline_s, change, broken)
        self.f_nominal, self.xi_nominal = f_nominal, xi_nominal
        self.hop, self.span, self.refit_hops = hop, span, refit_hops
        self._bucket: int | None = None  # the data-clock bucket of the last fit

    def retune(self, change: float, broken: float) -> None:
        self.watch.retune(change, broken)

    def add(self, role: str, spectra: CArray, first_start: int) -> None:
        self.pairs.add(role, spectra, first_start)

    def update(self, epoch: int, t: float, lines: list[float]) -> MountFit | None:
        """Fit when the data clock entered a new refit bucket and enough pairs are averaged; the fit, or None."""
        tr = self.pairs
        bucket = ((epoch - self.span) // self.hop) // self.refit_hops
        if tr.n < max(8, tr.capacity // 2) or bucket == self._bucket:
            return None
        self._bucket = bucket
        f, h1, coh = tr.estimate()
        fit = fit_mount(f, h1, coh, tr.n, self.f_nominal, self.xi_nominal, lines)
        self.watch.update(t, fit)
        return fit

    def to_json(self) -> dict[str, object]:
        return self.watch.to_json()
