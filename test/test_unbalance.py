"""The unbalance estimate inverts the model FRF: U = A / (|H(Ω)|·Ω²)."""

import numpy as np
import pytest

from carbody_monitor.analysis.unbalance import UnbalanceEstimator
from carbody_monitor.model.assembly import assemble, carbody, equipment
from carbody_monitor.model.synthesis import Synthesizer


def test_estimate_recovers_unbalance_of_a_synthesised_parked_car(cfg):
    est = UnbalanceEstimator(cfg)
    item = cfg.monitored_item
    model = assemble(cfg.vehicle, cfg.equipment)
    fs = 2048.0
    syn = Synthesizer(model, [equipment(item.name), carbody(item.x_m)], fs, None)
    syn.step(int(10 * fs))
    y = syn.step(int(8 * fs))
    t = np.arange(y.shape[1]) / fs
    basis = np.vstack([np.sin(2 * np.pi * 37.5 * t), np.cos(2 * np.pi * 37.5 * t)]).T
    coef, *_ = np.linalg.lstsq(basis, y.T, rcond=None)
    amp = np.hypot(coef[0], coef[1])
    # 0.11 % is the first-order-hold error of a sampled 37.5 Hz force at 2048 Hz: 1 − sinc²
    e = est.estimate(item.name, "equipment", 37.5, float(amp[0]), 0.01)
    assert e.unbalance_gm == pytest.approx(item.unbalance_gm, rel=2e-3)
    assert e.std_gm == pytest.approx(0.01 * e.unbalance_gm)
    f = est.estimate(item.name, "floor", 37.5, float(amp[1]), 0.01)
    assert f.unbalance_gm == pytest.approx(item.unbalance_gm, rel=2e-3)
