"""Assembled matrices: the source table's uncoupled frequencies, symmetry, masses, coupled modes."""

import dataclasses

import numpy as np
import pytest

from carbody_monitor.errors import ModelError
from carbody_monitor.model.assembly import assemble, carbody, uncoupled_frequencies
from carbody_monitor.model.statespace import natural_frequencies
from carbody_monitor.model.vehicle import Equipment, VehicleParams


def test_uncoupled_frequencies_match_source_table():
    f = uncoupled_frequencies(assemble(VehicleParams()))
    assert f.carbody_bounce == pytest.approx(0.754, abs=0.0015)
    assert f.carbody_pitch == pytest.approx(0.836, abs=0.0015)
    assert f.bogie_bounce == pytest.approx(5.99, abs=0.01)
    assert f.bogie_pitch == pytest.approx(7.10, abs=0.01)


def test_uncoupled_frequencies_follow_springs_in_series_formula():
    v = dataclasses.replace(VehicleParams(), k1=2.0e6, k2=4.0e5)
    f = uncoupled_frequencies(assemble(v))
    k_series = 2 * (v.k2 * 2 * v.k1) / (v.k2 + 2 * v.k1)
    assert f.carbody_bounce == pytest.approx(np.sqrt(k_series / v.m_c) / (2 * np.pi), rel=1e-12)
    assert f.carbody_pitch == pytest.approx(np.sqrt(k_series * v.l_b**2 / v.J_c) / (2 * np.pi), rel=1e-12)


def test_coupled_frequencies_close_to_uncoupled_and_bending():
    m = assemble(VehicleParams())
    fn, zeta = natural_frequencies(m)
    assert fn[0] == pytest.approx(0.754, rel=0.05)
    assert fn[1] == pytest.approx(0.836, rel=0.05)
    np.testing.assert_allclose(fn[2:5], m.bending_hz, rtol=0.01)
    assert np.all(zeta > 0)


def test_matrices_symmetric_and_positive():
    items = [
        Equipment(name="a", mass_kg=900, x_m=1.0, f_mount_hz=7.0),
        Equipment(name="b", mass_kg=300, x_m=-5.0, mount="rigid"),
    ]
    m = assemble(VehicleParams(), items)
    for mat in (m.M, m.C, m.K):
        np.testing.assert_allclose(mat, mat.T, atol=1e-9 * np.abs(mat).max())
    assert np.all(np.linalg.eigvalsh(m.M) > 0)
    assert np.all(np.linalg.eigvalsh(m.K) > 0)
    # total vertical mass seen by a uniform vertical translation of everything
    ones = np.zeros(m.n_dof)
    ones[0] = 1.0
    ones[m.n_body] = ones[m.n_body + 2] = 1.0
    ones[m.elastic_dof["a"]] = 1.0
    assert ones @ m.M @ ones == pytest.approx(44000 + 2 * 2400 + 900 + 300)
    # a rigid translation stretches no spring but the primaries (wheelsets held)
    k_prim = ones @ m.K @ ones
    assert k_prim == pytest.approx(4 * VehicleParams().k1)


def test_item_off_the_car_body_is_refused():
    with pytest.raises(ModelError, match=r"\|x_m\| < L/2"):
        assemble(VehicleParams(), [Equipment(name="a", mass_kg=1, x_m=13.0, f_mount_hz=5)])


def test_output_rows():
    m = assemble(VehicleParams(), [Equipment(name="a", mass_kg=900, x_m=1.0, f_mount_hz=7.0)])
    r = m.output_row(carbody(0.0))
    assert r[0] == 1.0 and r[1] == 0.0
    with pytest.raises(ModelError, match="off the car body"):
        m.output_row(carbody(20.0))


@pytest.mark.parametrize("stiff", [0.5, 1.0, 4.0])
def test_the_undamped_modes_equal_scipy_generalized_eigh(stiff):
    import scipy.linalg

    from carbody_monitor.model.config import load_vehicle_config
    from carbody_monitor.model.statespace import undamped_modes

    cfg = load_vehicle_config()
    items = [e.with_(k_mount_n_per_m=e.stiffness * stiff) if not e.rigid else e for e in cfg.equipment]
    m = assemble(cfg.vehicle, items)
    w2, phi = undamped_modes(m)
    ref = scipy.linalg.eigh(m.K, m.M, eigvals_only=True)
    assert np.allclose(w2, ref, rtol=1e-11, atol=0)
    assert np.allclose(phi.T @ m.M @ phi, np.eye(w2.size), atol=1e-12)  # mass-normalised
    assert np.allclose(m.K @ phi, m.M @ phi * w2, rtol=0, atol=1e-9 * w2.max() * np.abs(m.M @ phi).max())
