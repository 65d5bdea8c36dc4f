"""Channel health: flat and clipped detection, status levels and staleness."""

import numpy as np

from carbody_monitor.analysis.health import ChannelHealth, is_clipped, is_flat


def test_flat_and_clipped():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(2048)
    assert not is_flat(x, 1e-6) and is_flat(np.full(2048, 9.81), 1e-6)
    assert not is_clipped(x)
    assert is_clipped(np.clip(x, -1.5, 1.5))
    assert not is_clipped(np.sin(np.linspace(0, 20 * np.pi, 2048)))


def test_status_levels():
    h = ChannelHealth(hold_s=10.0, stale_timeout_s=3.0)
    assert h.status(0.0)[0] == "STALE"
    h.received(1.0, 256)
    assert h.status(1.5) == ("OK", "ok")
    h.report("gap", 2.0, 3)
    level, msg = h.status(2.5)
    assert level == "WARN" and "gap (3)" in msg
    h.received(13.0, 256)
    assert h.status(13.0)[0] == "OK"  # the gap is older than hold_s
    h.report("nonfinite", 13.0)
    assert h.status(13.5)[0] == "ERROR"
    assert h.status(20.0)[0] == "STALE"


def test_a_quantised_quiet_signal_is_not_clipped_a_saturated_one_is():
    """A phone's 0.014 m/s² steps at rest repeat every value, the extremes no more than the rest."""
    rng = np.random.default_rng(4)
    quiet = 9.544 + 0.014 * np.round(rng.normal(0, 0.6, 2048))
    assert not is_clipped(quiet)
    loud = 9.544 + np.clip(3 * np.sin(np.linspace(0, 40 * np.pi, 2048)), -2.0, 2.0)
    assert is_clipped(loud)
