"""Assembly of the vertical model's matrices ``M q̈ + C q̇ + K q = K_w z_w + C_w ż_w + B_u f_u``.

Degrees of freedom, in order::

    z_c, θ_c, q_1 … q_n,  z_b1, θ_b1, z_b2, θ_b2,  z_e (one per elastically mounted item)

Every connection is a spring–damper between two points, assembled as ``k·g·gᵀ`` with ``g``
the row that maps ``q`` to the relative displacement — the equations of vertical-model.md
written once. A rigidly mounted item adds its mass to the car body as a point mass
``m_e·b(x_e)·b(x_e)ᵀ`` and its unbalance force acts on the car body at ``x_e``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.errors import ModelError
from carbody_monitor.model.beam import bending_frequencies, mode_shapes
from carbody_monitor.model.vehicle import Equipment, VehicleParams

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclasses.dataclass(frozen=True)
class Output:
    """A measured quantity (vertical acceleration, m/s²).

    ``kind`` is ``"carbody"`` (at ``x_m``), ``"equipment"`` (item ``item``) or ``"bogie"``
    (frame ``bogie`` = 1 front, 2 rear).
    """

    kind: str
    x_m: float = 0.0
    item: str = ""
    bogie: int = 0

    @property
    def label(self) -> str:
        if self.kind == "carbody":
            return f"carbody@{self.x_m:+.3f}m"
        if self.kind == "equipment":
            return f"equipment:{self.item}"
        return f"bogie{self.bogie}"


def carbody(x_m: float) -> Output:
    """Car-body floor vertical acceleration at ``x_m`` from the centre."""
    return Output("carbody", x_m=float(x_m))


def equipment(name: str) -> Output:
    """Vertical acceleration of an equipment item."""
    return Output("equipment", item=name)


def bogie(i: int) -> Output:
    """Bounce acceleration of bogie frame ``i`` (1 front, 2 rear)."""
    return Output("bogie", bogie=i)


@dataclasses.dataclass(frozen=True)
class Maxwell:
    """A damper ``c`` in series with a stiffness ``k_s`` (end bushings, oil column): a Maxwell element.

    Its elongation is ``g·q − w·z_w`` (``w`` picks a wheelset input for a primary damper, zero otherwise).
    In the frequency domain it is the complex stiffness ``iωc·k_s / (k_s + iωc)``: a dashpot at low
    frequency, the spring ``k_s`` above ``k_s / (2πc)`` Hz; ``k_s → ∞`` is the Kelvin–Voigt dashpot.
    """

    g: Array  # (n_dof,)
    w: Array  # (4,) wheelset-input row
    c: float  # N·s/m
    k_s: float  # N/m

    def stiffness(self, omega: Array) -> CArray:
        """Complex dynamic stiffness (N/m) at angular frequencies ``omega`` (rad/s)."""
        return maxwell_stiffness(omega, self.c, self.k_s)


def maxwell_stiffness(omega: Array, c: Any, k_s: Any) -> CArray:
    """``iωc·k_s / (k_s + iωc)`` (N/m) of a Maxwell element at ``omega`` (rad/s), ``c`` (N·s/m) and ``k_s`` (N/m)
    scalars or arrays that broadcast with it (one damper in each of several models)."""
    iwc = 1j * np.asarray(omega, dtype=float) * c
    return iwc * k_s / (k_s + iwc)  # type: ignore[no-any-return]


@dataclasses.dataclass(frozen=True)
class StructuralModel:
    """Assembled second-order model of one car.

    Attributes
    ----------
    M, C, K : ndarray (n_dof, n_dof)
        Mass (kg), damping (N·s/m) and stiffness (N/m) matrices.
    Kw, Cw : ndarray (n_dof, 4)
        Input matrices of the wheelset displacements ``z_w`` (m) and velocities ``ż_w`` (m/s).
    Bu : ndarray (n_dof, n_items)
        Input matrix of the equipment forces (N), one column per item.
    wheel_offsets_m : ndarray (4,)
        Distance of each wheelset behind the leading one, d_a (m).
    maxwell : tuple of Maxwell
        Dampers with a series stiffness; they are not in ``C``/``Cw`` (their force is a state).
    """

    vehicle: VehicleParams
    items: tuple[Equipment, ...]
    M: Array
    C: Array
    K: Array
    Kw: Array
    Cw: Array
    Bu: Array
    wheel_offsets_m: Array
    bending_hz: Array
    elastic_dof: dict[str, int]
    maxwell: tuple[Maxwell, ...] = ()

    @property
    def n_dof(self) -> int:
        return int(self.M.shape[0])

    @property
    def n_body(self) -> int:
        """Number of car-body coordinates, 2 + n_modes."""
        return 2 + self.vehicle.n_modes

    def body_row(self, x_m: float) -> Array:
        """Row b(x) with w(x) = b(x)·q: the car-body vertical displacement at ``x_m``."""
        v = self.vehicle
        if abs(x_m) > v.L / 2 + 1e-9:
            raise ModelError(f"x = {x_m:g} m is off the car body (allowed: |x| <= L/2 = {v.L / 2:g} m)")
        return _body_row(v, self.n_dof, x_m)

    def output_row(self, out: Output) -> Array:
        """Row r with (displacement of ``out``) = r·q."""
        if out.kind == "carbody":
            return self.body_row(out.x_m)
        if out.kind == "bogie":
            if out.bogie not in (1, 2):
                raise ModelError(f"bogie = {out.bogie} (allowed: 1 or 2)")
            r = np.zeros(self.n_dof)
            r[self.n_body + 2 * (out.bogie - 1)] = 1.0
            return r
        if out.kind == "equipment":
            item = self.item(out.item)
            if item.rigid:
                return self.body_row(item.x_m)
            r = np.zeros(self.n_dof)
            r[self.elastic_dof[item.name]] = 1.0
            return r
        raise ModelError(f"output kind = {out.kind!r} (allowed: carbody, equipment, bogie)")

    def item(self, name: str) -> Equipment:
        for e in self.items:
            if e.name == name:
                return e
        raise ModelError(f"no equipment item {name!r} (items: {', '.join(e.name for e in self.items)})")

    def item_index(self, name: str) -> int:
        return [e.name for e in self.items].index(self.item(name).name)


def _body_row(v: VehicleParams, n_dof: int, x_m: float) -> Array:
    r = np.zeros(n_dof)
    r[0] = 1.0
    r[1] = x_m
    if v.n_modes:
        r[2 : 2 + v.n_modes] = mode_shapes(v.n_modes, v.L, x_m)
    return r


def _spring(mat: Array, coef: float, g: Array) -> None:
    mat += coef * np.outer(g, g)


def assemble(vehicle: VehicleParams, items: Sequence[Equipment] = ()) -> StructuralModel:
    """Assemble the vertical model of ``vehicle`` carrying ``items``.

    Parameters
    ----------
    vehicle : VehicleParams
        Car body, bogies and suspensions.
    items : sequence of Equipment
        Underframe equipment; elastic items get a bounce DOF, rigid ones become point masses.

    Returns
    -------
    StructuralModel
    """
    v = vehicle
    nb = 2 + v.n_modes
    elastic = [e for e in items if not e.rigid]
    for e in items:
        if abs(e.x_m) >= v.L / 2:
            raise ModelError(f"{e.name}: x_m = {e.x_m:g} m (allowed: |x_m| < L/2 = {v.L / 2:g} m)")
    n_dof = nb + 4 + len(elastic)
    elastic_dof = {e.name: nb + 4 + j for j, e in enumerate(elastic)}
    M, C, K = (np.zeros((n_dof, n_dof)) for _ in range(3))
    maxwell: list[Maxwell] = []
    f_bend = _carbody(v, M, C, K)
    _bogies(v, n_dof, M, C, K, maxwell)
    Kw, Cw = _primary(v, n_dof, C, K, maxwell)
    Bu = _equipment(v, n_dof, items, elastic_dof, M, C, K)
    offsets = np.array([0.0, 2 * v.l_w, 2 * v.l_b, 2 * v.l_b + 2 * v.l_w])
    return StructuralModel(
        vehicle=v, items=tuple(items), M=M, C=C, K=K, Kw=Kw, Cw=Cw, Bu=Bu, wheel_offsets_m=offsets,
        bending_hz=f_bend, elastic_dof=elastic_dof, maxwell=tuple(maxwell),
    )


def _carbody(v: VehicleParams, M: Array, C: Array, K: Array) -> Array:
    """Car body: rigid bounce and pitch, flexible modes with modal mass m_c; returns the bending frequencies (Hz)."""
    n = v.n_modes
    f_bend = bending_frequencies(n, v.L, v.bending_stiffness, v.rho_a)
    w_bend = 2 * math.pi * f_bend
    M[0, 0] = v.m_c
    M[1, 1] = v.J_c
    for k in range(n):
        M[2 + k, 2 + k] = v.m_c
        C[2 + k, 2 + k] = 2 * v.zeta_bend * w_bend[k] * v.m_c
        K[2 + k, 2 + k] = v.m_c * w_bend[k] ** 2
    return f_bend


def _bogies(v: VehicleParams, n_dof: int, M: Array, C: Array, K: Array, maxwell: list[Maxwell]) -> None:
    """Bogie frames and the secondary suspension between them and the car body."""
    nb = 2 + v.n_modes
    for i, xb in enumerate((v.l_b, -v.l_b)):
        iz, ith = nb + 2 * i, nb + 2 * i + 1
        M[iz, iz] = v.m_b
        M[ith, ith] = v.J_b
        g = -_body_row(v, n_dof, xb)
        g[iz] += 1.0
        _spring(K, v.k2, g)
        if v.k2_series is None:
            _spring(C, v.c2, g)
        elif v.c2 > 0:
            maxwell.append(Maxwell(g, np.zeros(4), v.c2, v.k2_series))


def _primary(v: VehicleParams, n_dof: int, C: Array, K: Array, maxwell: list[Maxwell]) -> tuple[Array, Array]:
    """Primary suspension: axle a on bogie i, relative displacement z_wa − u_a; returns (Kw, Cw)."""
    nb = 2 + v.n_modes
    x_bogie = (v.l_b, -v.l_b)
    x_axle = (v.l_b + v.l_w, v.l_b - v.l_w, -v.l_b + v.l_w, -v.l_b - v.l_w)
    Kw = np.zeros((n_dof, 4))
    Cw = np.zeros((n_dof, 4))
    for a, xa in enumerate(x_axle):
        i = 0 if a < 2 else 1
        h = np.zeros(n_dof)
        h[nb + 2 * i] = 1.0
        h[nb + 2 * i + 1] = xa - x_bogie[i]
        _spring(K, v.k1, h)
        Kw[:, a] = v.k1 * h
        if v.k1_series is None:
            _spring(C, v.c1, h)
            Cw[:, a] = v.c1 * h
        elif v.c1 > 0:
            maxwell.append(Maxwell(h, np.eye(4)[a], v.c1, v.k1_series))
    return Kw, Cw


def _equipment(
    v: VehicleParams, n_dof: int, items: Sequence[Equipment], elastic_dof: dict[str, int], M: Array, C: Array,
    K: Array,
) -> Array:
    """Equipment: rigid items as point masses on the body, elastic ones on their mounts; returns Bu."""
    Bu = np.zeros((n_dof, len(items)))
    for j, e in enumerate(items):
        b = _body_row(v, n_dof, e.x_m)
        if e.rigid:
            M += e.mass_kg * np.outer(b, b)
            Bu[:, j] = b
        else:
            ie = elastic_dof[e.name]
            M[ie, ie] = e.mass_kg
            g = -b
            g[ie] += 1.0
            _spring(K, e.stiffness, g)
            _spring(C, e.damping, g)
            Bu[ie, j] = 1.0
    return Bu


@dataclasses.dataclass(frozen=True)
class UncoupledFrequencies:
    """Natural frequencies of each body alone (Hz), as in the source table."""

    carbody_bounce: float
    carbody_pitch: float
    bogie_bounce: float
    bogie_pitch: float


def uncoupled_frequencies(model: StructuralModel) -> UncoupledFrequencies:
    """Uncoupled frequencies computed from the assembled matrices.

    The car body's rigid modes use the stiffness statically condensed over the bogie DOFs
    (primary and secondary springs in series); a bogie's use its own diagonal stiffness
    with the car body held.
    """
    nb = model.n_body
    K, M = model.K, model.M
    body = [0, 1]
    bog = list(range(nb, nb + 4))
    Kcond = K[np.ix_(body, body)] - K[np.ix_(body, bog)] @ np.linalg.solve(K[np.ix_(bog, bog)], K[np.ix_(bog, body)])

    def f(k: float, m: float) -> float:
        return math.sqrt(k / m) / (2 * math.pi)

    return UncoupledFrequencies(
        carbody_bounce=f(Kcond[0, 0], M[0, 0]),
        carbody_pitch=f(Kcond[1, 1], M[1, 1]),
        bogie_bounce=f(K[nb, nb], M[nb, nb]),
        bogie_pitch=f(K[nb + 1, nb + 1], M[nb + 1, nb + 1]),
    )


def assemble_shared(vehicle: VehicleParams, items: tuple[Equipment, ...] = ()) -> StructuralModel:
    """:func:`assemble`, once per distinct ``(vehicle, items)`` in a process — the fleet analyses hundreds of bags
    of one series of cars, each of which checks and perturbs the same configuration — its arrays read-only, since
    every caller shares the one model. Parts that cannot be a key (an item with a mapping inside, e.g. a bearing's
    geometry) are assembled anew each time."""
    try:
        hash((vehicle, items))
    except TypeError:
        return assemble(vehicle, items)
    return _assemble_once(vehicle, items)


@functools.lru_cache(maxsize=256)
def _assemble_once(vehicle: VehicleParams, items: tuple[Equipment, ...]) -> StructuralModel:
    model = assemble(vehicle, items)
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return model
