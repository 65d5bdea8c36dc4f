"""The unbalance estimate inverts the model FRF: U = A / (|H(Ω)|·Ω²)."""

import numpy as np
import pytest
from synthutil import steady_line_amplitudes

from carbody_monitor.analysis.unbalance import UnbalanceEstimator
from carbody_monitor.model.assembly import assemble, carbody, equipment


def test_estimate_recovers_unbalance_of_a_synthesised_parked_car(cfg):
    est = UnbalanceEstimator(cfg)
    item = cfg.monitored_item
    model = assemble(cfg.vehicle, cfg.equipment)
    amp = steady_line_amplitudes(model, [equipment(item.name), carbody(item.x_m)], 37.5)
    # 0.11 % is the first-order-hold error of a sampled 37.5 Hz force at 2048 Hz: 1 − sinc²
    e = est.estimate(item.name, "equipment", 37.5, float(amp[0]), 0.01)
    assert e.unbalance_gm == pytest.approx(item.unbalance_gm, rel=2e-3)
    # the measurement's 1 % and the model's tolerances propagated, in quadrature
    assert e.std_gm == pytest.approx(np.hypot(0.01, e.rel_std_model) * e.unbalance_gm)
    assert e.rel_std_psd == 0.01 and 0.03 < e.rel_std_model < 0.2
    f = est.estimate(item.name, "floor", 37.5, float(amp[1]), 0.01)
    assert f.unbalance_gm == pytest.approx(item.unbalance_gm, rel=2e-3)


def test_the_tolerance_propagation_matches_an_independent_monte_carlo(cfg):
    """u_model from +-1 sigma steps against 400 cars drawn from the tolerances (normal), |H| computed directly."""
    import dataclasses

    from carbody_monitor.model.frf import force_frf

    est = UnbalanceEstimator(cfg)
    item = cfg.monitored_item
    g0, u = est.gain(item.name, "equipment", 37.5)
    tol = cfg.tolerances
    rng = np.random.default_rng(17)
    logs = []
    for _ in range(400):
        e = dataclasses.replace(
            item.with_(k_mount_n_per_m=item.stiffness * (1 + tol.mount_stiffness_rel * rng.standard_normal())),
            mass_kg=item.mass_kg * (1 + tol.equipment_mass_rel * rng.standard_normal()),
            xi_mount=item.xi_mount * max(1 + tol.mount_damping_rel * rng.standard_normal(), 0.05),
            x_m=item.x_m + tol.position_m * rng.standard_normal(),
        )
        car = cfg.replace_item(e)
        f_1 = car.vehicle.f_1 * (1 + tol.first_bending_rel * rng.standard_normal())
        body = dataclasses.replace(car.vehicle, f_1=f_1)
        car = dataclasses.replace(car, vehicle=body)
        m = assemble(car.vehicle, car.equipment)
        h = abs(force_frf(m, [equipment(item.name)], item.name, [37.5])[0, 0])
        # the model's form error: a car built otherwise than the beam model, a log-normal factor of its 1 sigma
        form = np.exp(tol.model_form_rel * rng.standard_normal())
        logs.append(np.log(h * form * (1 + tol.sensor_gain_rel * rng.standard_normal())))
    assert np.exp(np.mean(logs)) == pytest.approx(g0, rel=0.03)
    assert np.std(logs) == pytest.approx(u, rel=0.2)


def test_estimators_of_one_car_share_its_model_variants_and_give_the_gains_of_new_ones(cfg):
    """The fleet builds an estimator a bag: the eleven variants and their stack are built once per car (read-only),
    and built anew they give the same bits; other tolerances or an identified mount are other variants."""
    import dataclasses

    from carbody_monitor.analysis import unbalance

    item = cfg.monitored_item.name
    a, b = UnbalanceEstimator(cfg), UnbalanceEstimator(cfg)
    g = a.gain(item, "floor", 37.3)
    assert b.gain(item, "floor", 37.3) == g
    assert b._stacks[item] is a._stacks[item] and b._variants(item) is not a._variants(item)
    stack = a._stacks[item][1]
    assert stack is not None and not stack.K.flags.writeable and not stack.G.flags.writeable
    unbalance._SHARED.clear()
    fresh = UnbalanceEstimator(cfg)
    assert fresh.gain(item, "floor", 37.3) == g and fresh._stacks[item] is not a._stacks[item]
    tight = dataclasses.replace(cfg, tolerances=dataclasses.replace(cfg.tolerances, mount_stiffness_rel=0.02))
    g_tight = UnbalanceEstimator(tight).gain(item, "floor", 37.3)
    assert g_tight[0] == g[0] and g_tight[1] < g[1]  # the same nominal car, a smaller spread
    a.use_mount(item, 0.7 * cfg.monitored_item.stiffness, 0.05)
    assert a.gain(item, "floor", 37.3)[0] != g[0] and b.gain(item, "floor", 37.3) == g
