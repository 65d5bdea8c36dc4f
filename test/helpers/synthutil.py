"""Helper of the model tests: the steady 1× amplitude the time synthesis gives, fitted by least squares."""

from __future__ import annotations

import numpy as np

from carbody_monitor.model.synthesis import Synthesizer


def steady_line_amplitudes(
    model, outputs, f_hz: float, fs: float = 2048.0, settle_s: float = 10.0, record_s: float = 8.0
):
    """Amplitude (0-pk) at ``f_hz`` of each output of a parked synthesis, after ``settle_s`` of transient.

    A sine and a cosine at ``f_hz`` are fitted to ``record_s`` of samples (300 periods of 37.5 Hz by default).
    """
    syn = Synthesizer(model, outputs, fs, None)
    syn.step(int(settle_s * fs))
    y = syn.step(int(record_s * fs))
    t = np.arange(y.shape[1]) / fs
    basis = np.vstack([np.sin(2 * np.pi * f_hz * t), np.cos(2 * np.pi * f_hz * t)]).T
    coef, *_ = np.linalg.lstsq(basis, y.T, rcond=None)
    return np.hypot(coef[0], coef[1])
