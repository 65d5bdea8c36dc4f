"""FRFs against analytic cases: SDOF transmissibility, rigid as the limit of a stiff mount, RMS."""

import dataclasses

import numpy as np
import pytest

from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.frf import force_frf, force_frf_stack, rms_response, stack_models, track_frf, unbalance_lines
from carbody_monitor.model.vehicle import Equipment, TrackParams, VehicleParams


def transmissibility(r, xi):
    return np.sqrt(1 + (2 * xi * r) ** 2) / np.sqrt((1 - r**2) ** 2 + (2 * xi * r) ** 2)


@pytest.fixture(scope="module")
def heavy_body():
    # A car body a million times heavier than the item behaves as rigid ground for its mount.
    v = VehicleParams()
    return dataclasses.replace(v, m_c=v.m_c * 1e6, J_c=v.J_c * 1e6)


@pytest.mark.parametrize("r", [0.3, 0.8, 1.0, 1.5, 3.05, 5.28])
def test_force_transmissibility_of_mount_on_rigid_ground(heavy_body, r):
    fe, xi = 7.1, 0.1
    item = Equipment(name="a", mass_kg=980, x_m=1.0, f_mount_hz=fe, xi_mount=xi)
    f = [r * fe]
    elastic = force_frf(assemble(heavy_body, [item]), [carbody(1.0)], "a", f)[0, 0]
    rigid = force_frf(assemble(heavy_body, [item.with_(mount="rigid")]), [carbody(1.0)], "a", f)[0, 0]
    assert abs(elastic / rigid) == pytest.approx(transmissibility(r, xi), rel=1e-4)


@pytest.mark.parametrize("r", [0.5, 1.0, 2.0, 4.0])
def test_base_excitation_transmissibility(heavy_body, r):
    fe, xi = 6.0, 0.2
    item = Equipment(name="a", mass_kg=500, x_m=-2.0, f_mount_hz=fe, xi_mount=xi)
    m = assemble(heavy_body, [item])
    h = track_frf(m, [carbody(-2.0), equipment("a")], [r * fe], 80.0)
    assert abs(h[1, 0] / h[0, 0]) == pytest.approx(transmissibility(r, xi), rel=1e-4)


def test_rigid_mount_is_the_limit_of_a_stiff_elastic_mount():
    v = VehicleParams()
    item = Equipment(name="a", mass_kg=980, x_m=1.0, f_mount_hz=20000.0, xi_mount=0.05, rotor_hz=37.5)
    outs = [carbody(0.0), carbody(1.0), equipment("a")]
    f = np.array([0.8, 5.0, 10.0, 27.0, 37.5, 52.0])
    stiff, rigid = assemble(v, [item]), assemble(v, [item.with_(mount="rigid")])
    np.testing.assert_allclose(force_frf(stiff, outs, "a", f), force_frf(rigid, outs, "a", f), rtol=2e-3)
    np.testing.assert_allclose(track_frf(stiff, outs, f, 83.3), track_frf(rigid, outs, f, 83.3), rtol=2e-3)


def test_frf_static_limit_and_parked_vehicle():
    m = assemble(VehicleParams())
    # at very low frequency the car body follows the track: acceleration ≈ −ω²·z
    f = 1e-3
    h = track_frf(m, [carbody(0.0)], [f], 80.0)[0, 0]
    assert abs(h) == pytest.approx((2 * np.pi * f) ** 2, rel=1e-3)
    assert np.all(track_frf(m, [carbody(0.0)], [1.0, 2.0], 0.0) == 0)


def test_rms_combines_track_and_lines():
    v = VehicleParams()
    item = Equipment(
        name="a", mass_kg=980, x_m=1.0, f_mount_hz=7.1, rotor_hz=37.5, unbalance_gm=10.0, harmonic2_ratio=0.2
    )
    m = assemble(v, [item])
    lines = unbalance_lines(m)
    assert [ln.f_hz for ln in lines] == [37.5, 75.0]
    assert lines[0].force_n == pytest.approx(0.010 * (2 * np.pi * 37.5) ** 2)
    r = rms_response(m, [carbody(1.0)], TrackParams(), 300 / 3.6)
    h1 = force_frf(m, [carbody(1.0)], "a", [37.5, 75.0])[0]
    expected_lines = np.sqrt((abs(h1[0]) * lines[0].force_n) ** 2 / 2 + (abs(h1[1]) * lines[1].force_n) ** 2 / 2)
    assert r.lines[0] == pytest.approx(expected_lines, rel=1e-12)
    assert 0.01 < r.track[0] < 0.2  # a few hundredths of m/s² at 300 km/h, as measured lines give
    assert r.total[0] == pytest.approx(np.hypot(r.track[0], r.lines[0]))
    parked = rms_response(m, [carbody(1.0)], TrackParams(), 0.0)
    assert parked.track[0] == 0 and parked.lines[0] == pytest.approx(expected_lines)


@pytest.mark.parametrize("band", [None, (35.0, 40.0)])
def test_rms_grid_matches_a_fine_linear_integration(band):
    """The linear-then-geometric grid against 1 mHz steps: a light 3 Hz mount, Maxwell dampers, 0.5 m track."""
    from scipy.integrate import trapezoid

    from carbody_monitor.model.track import temporal_psd

    veh = VehicleParams(k1_series=5e6, k2_series=5e6)
    track = TrackParams(extend_to_m=0.5, contact_patch_m=0.013)
    item = Equipment(name="e", mass_kg=980.0, x_m=1.0, f_mount_hz=3.0, xi_mount=0.02, rotor_hz=37.5)
    model = assemble(veh, [item])
    outs = [carbody(0.0), carbody(1.0)]
    v = 350 / 3.6
    r = rms_response(model, outs, track, v, band_hz=band)
    lo, hi = band if band else (v / track.wavelength_max_m, v / track.shortest_m)
    f = np.linspace(lo, hi, int((hi - lo) / 0.001) + 1)
    psd = np.abs(track_frf(model, outs, f, v)) ** 2 * temporal_psd(track, f, v)[None, :]
    np.testing.assert_allclose(r.track, np.sqrt(trapezoid(psd, f, axis=1)), rtol=1e-4)


def test_stacked_variants_give_the_bits_of_each_model_alone():
    # the estimator's eleven variants of the packaged car (with its Maxwell dampers): the stack solves them at once
    from carbody_monitor.analysis.unbalance import UnbalanceEstimator
    from carbody_monitor.model.config import load_vehicle_config
    cfg = load_vehicle_config()
    item = cfg.monitored_item.name
    models = list(UnbalanceEstimator(cfg)._variants(item).values())
    assert len(models) == 11 and models[0].maxwell
    stack = stack_models(models)
    assert stack is not None
    rng = np.random.default_rng(5)
    for outs in ([equipment(item)], [carbody(cfg.monitored_item.x_m), equipment(item), carbody(-9.0)]):
        for f in (0.0, *rng.uniform(0.5, 300.0, 40)):
            alone = np.array([force_frf(m, outs, item, [f])[:, 0] for m in models])
            assert np.array_equal(force_frf_stack(stack, outs, item, float(f)), alone)


def test_models_of_different_structure_are_not_stacked():
    v = VehicleParams()
    one = assemble(v, [Equipment(name="a", mass_kg=500, x_m=1.0, f_mount_hz=9.0)])
    two = assemble(v, [Equipment(name="a", mass_kg=500, x_m=1.0, f_mount_hz=9.0),
                       Equipment(name="b", mass_kg=200, x_m=-3.0, f_mount_hz=12.0)])
    assert stack_models([one, two]) is None and stack_models([]) is None


def test_a_stack_without_maxwell_dampers_gives_each_models_bits():
    v = VehicleParams()
    items = [Equipment(name="a", mass_kg=500, x_m=1.0, f_mount_hz=f) for f in (7.0, 9.0, 11.0)]
    models = [assemble(v, [e]) for e in items]
    assert not models[0].maxwell
    stack = stack_models(models)
    assert stack is not None and stack.G.shape == (0, 3, models[0].n_dof, models[0].n_dof)
    for f in (0.0, 3.3, 9.0, 41.7):
        alone = np.array([force_frf(m, [carbody(0.5), equipment("a")], "a", [f])[:, 0] for m in models])
        assert np.array_equal(force_frf_stack(stack, [carbody(0.5), equipment("a")], "a", f), alone)
