"""First-order (state-space) form of the assembled model.

State ``x = [q; q̇]``, input ``u = [z_w (4); ż_w (4); f_u (one per item)]`` in m, m/s and N,
outputs the vertical accelerations (m/s²) of the requested :class:`Output` points::

    ẋ = A x + B u,      y = C x + D u

The accelerations have a direct feed-through ``D`` from the damper velocities and the forces.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.model.assembly import Output, StructuralModel

Array = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class StateSpace:
    """Continuous-time state space (A, B, C, D) of a model and its outputs."""

    A: Array
    B: Array
    C: Array
    D: Array
    outputs: tuple[Output, ...]
    n_items: int

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.B.shape[1])


def state_space(model: StructuralModel, outputs: Sequence[Output]) -> StateSpace:
    """State space of ``model`` with accelerations of ``outputs`` as outputs.

    States ``[q, q̇, f]``: ``f`` are the Maxwell dampers' forces (internal states),
    ``ḟ_j = k_j·(g_j·q̇ − w_j·ż_w) − (k_j/c_j)·f_j`` and ``M q̈ = −Kq − Cq̇ − Σ g_j f_j + Kw z_w + Cw ż_w + Bu u``.
    Inputs ``[z_w (4), ż_w (4), item forces]``.
    """
    n = model.n_dof
    m = len(model.maxwell)
    G = np.array([d.g for d in model.maxwell]).T.reshape(n, m)
    minv_k = np.linalg.solve(model.M, model.K)
    minv_c = np.linalg.solve(model.M, model.C)
    minv_g = np.linalg.solve(model.M, G)
    minv_in = np.linalg.solve(model.M, np.hstack([model.Kw, model.Cw, model.Bu]))
    ks = np.array([d.k_s for d in model.maxwell])
    rate = np.diag([d.k_s / d.c for d in model.maxwell]).reshape(m, m)
    A = np.block(
        [
            [np.zeros((n, n)), np.eye(n), np.zeros((n, m))],
            [-minv_k, -minv_c, -minv_g],
            [np.zeros((m, n)), ks[:, None] * G.T, -rate],
        ]
    )
    n_in = minv_in.shape[1]
    B_f = np.zeros((m, n_in))
    for j, d in enumerate(model.maxwell):
        B_f[j, 4:8] = -d.k_s * d.w  # the wheelset velocity end of a primary damper
    B = np.vstack([np.zeros((n, n_in)), minv_in, B_f])
    rows = np.array([model.output_row(o) for o in outputs]).reshape(len(outputs), n)
    C = np.hstack([-rows @ minv_k, -rows @ minv_c, -rows @ minv_g])
    D = rows @ minv_in
    return StateSpace(A=A, B=B, C=C, D=D, outputs=tuple(outputs), n_items=model.Bu.shape[1])


def natural_frequencies(model: StructuralModel) -> tuple[Array, Array]:
    """Damped natural frequencies (Hz) and damping ratios of the coupled model, ascending."""
    ss = state_space(model, ())
    lam = np.linalg.eigvals(ss.A)
    # oscillatory modes only: a repeated real (overdamped) eigenvalue may come back from LAPACK as a pair with
    # an imaginary part at rounding level (seen with numpy 1.26's OpenBLAS), which is not a mode
    lam = lam[lam.imag > 1e-9 * np.max(np.abs(lam))]
    wn = np.abs(lam)
    order = np.argsort(wn)
    return wn[order] / (2 * math.pi), -lam.real[order] / wn[order]


def undamped_modes(model: StructuralModel) -> tuple[Array, Array]:
    """``ω²`` (rad²/s², ascending) and the mode shapes (columns, ``φᵀ M φ = I``) of ``K φ = ω² M φ``.

    The generalized problem reduced to a standard symmetric one with the Cholesky factor of ``M = L Lᵀ``:
    ``A = L⁻¹ K L⁻ᵀ``, ``φ = L⁻ᵀ v`` (as LAPACK's sygv does), solved by :func:`numpy.linalg.eigh`. Why not
    :func:`scipy.linalg.eigh`: it was the loading of a vehicle configuration's only use of scipy, and any scipy
    subpackage imports scipy's array-API layer, ~0.3 s of CPU at every start of the CLI, a node or a worker.
    Equal to scipy's to ~1e-12 relative on the packaged cars (tested).
    """
    li = np.linalg.inv(np.linalg.cholesky(model.M))  # M is symmetric positive definite (assembly's test)
    a = li @ model.K @ li.T
    w2, v = np.linalg.eigh(0.5 * (a + a.T))
    return w2, li.T @ v
