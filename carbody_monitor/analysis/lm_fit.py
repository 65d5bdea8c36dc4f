"""Levenberg–Marquardt least squares for the analysis's small, smooth fits (the mount's three parameters).

Why our own and not :func:`scipy.optimize.least_squares` (MINPACK's ``lm``): the mount fit has three parameters,
an analytic Jacobian and about two hundred residuals, and importing scipy.optimize (with scipy.sparse and
scipy.spatial, which it imports) cost ~0.11 s of CPU at every start of ``analyze``: a thirtieth of a recorded
hour's block bag, more than all of that hour's mount fits (111 of ~1 ms). A fit costs about the same either way
(~6 evaluations of the residuals here against MINPACK's ~4, with less work around each) and finds the same
minimum to ~1e-7 (tested against scipy). The method is Marquardt's (the damping scaled by the diagonal of JᵀJ,
so the parameters' units do not matter) with Nielsen's update of the damping. A fit whose minimum lies outside
its caller's bounds is still left to scipy's bounded trust-region solver, imported only then.

References
----------
Marquardt, D. W., "An algorithm for least-squares estimation of nonlinear parameters", J. SIAM 11 (1963)
431–441. Madsen, K., Nielsen, H. B., Tingleff, O., *Methods for non-linear least squares problems*, 2nd ed.,
IMM DTU (2004), section 3.2 and Algorithm 3.16.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class LmResult:
    """The solution ``x``, its residuals ``fun`` and Jacobian ``jac`` (as ``least_squares`` names them)."""

    x: Array
    fun: Array
    jac: Array
    success: bool
    iterations: int


def levenberg_marquardt(
    resid: Callable[[Array], Array], jac: Callable[[Array], Array], x0: ArrayLike,
    xtol: float = 1e-10, ftol: float = 1e-15, max_iter: int = 200,
) -> LmResult:
    """Minimise ``‖resid(x)‖²`` from ``x0``; ``jac(x)`` is the residuals' Jacobian (n_residuals, n_parameters).

    Converged (``success``) when a step is shorter than ``xtol·(‖x‖ + xtol)`` or an accepted step lowers the cost
    by less than ``ftol`` of it; not when the residuals are not finite at ``x0`` or ``max_iter`` steps pass.
    """
    x = np.array(x0, dtype=np.float64)
    r = resid(x)
    cost = float(r @ r)
    if not np.isfinite(cost):
        return LmResult(x, r, np.zeros((r.size, x.size)), False, 0)
    j = jac(x)
    a, g = j.T @ j, j.T @ r
    mu, nu = 1e-3, 2.0  # the damping, relative to diag(JᵀJ), and its growth after a rejected step
    for it in range(1, max_iter + 1):
        d = np.diag(a)
        try:
            h = np.linalg.solve(a + np.diag(mu * d), -g)
        except np.linalg.LinAlgError:
            return LmResult(x, r, j, False, it)
        if not np.all(np.isfinite(h)):
            return LmResult(x, r, j, False, it)
        if float(np.linalg.norm(h)) <= xtol * (float(np.linalg.norm(x)) + xtol):
            return LmResult(x, r, j, True, it)
        x_new = x + h
        r_new = resid(x_new)
        cost_new = float(r_new @ r_new)
        predicted = float(h @ (mu * d * h - g))  # ‖r‖² − ‖r + J·h‖², > 0 for the damped step
        rho = (cost - cost_new) / predicted if predicted > 0 and np.isfinite(cost_new) else -1.0
        if rho <= 0:
            mu, nu = mu * nu, nu * 2
            continue
        small = cost - cost_new <= ftol * cost
        x, r, cost = x_new, r_new, cost_new
        j = jac(x)
        a, g = j.T @ j, j.T @ r
        mu, nu = mu * max(1 / 3, 1 - (2 * rho - 1) ** 3), 2.0
        if small:
            return LmResult(x, r, j, True, it)
    return LmResult(x, r, j, False, max_iter)
