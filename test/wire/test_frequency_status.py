"""The accelerometer topics' rate judged as diagnostic_updater's FrequencyStatus does (its messages and keys)."""

from __future__ import annotations

from carbody_monitor.wire.frequency_status import FrequencyCheck


def _run(rate_hz: float, seconds: int, target: float | None = 8.0) -> list[tuple[str, str, dict[str, str]]]:
    chk = FrequencyCheck(target, tolerance=0.1, window_size=5)
    out = []
    for k in range(seconds + 1):
        out.append(chk.report(float(k)))
        chk.tick(int(rate_hz))
    return out


def test_the_desired_frequency_is_met_within_the_tolerance():
    level, msg, values = _run(8, 10)[-1]
    assert (level, msg) == ("OK", "Desired frequency met")
    assert values["Actual frequency (Hz)"] == "8.000000" and values["Target frequency (Hz)"] == "8.000000"
    assert values["Events in window"] == "40" and values["Duration of window (s)"] == "5.000000"  # 5 reports


def test_too_low_too_high_and_none_are_named_as_diagnostic_updater_names_them():
    assert _run(7, 10)[-1][:2] == ("WARN", "Frequency too low.")  # 7 < 8 * 0.9
    assert _run(9, 10)[-1][:2] == ("WARN", "Frequency too high.")  # 9 > 8 * 1.1
    assert _run(0, 10)[-1][:2] == ("ERROR", "No events recorded.")
    assert _run(8, 10, target=None)[-1][0] == "OK"  # no stream description yet: nothing to judge against


def test_the_target_is_the_described_streams_messages_per_second():
    from types import SimpleNamespace

    from carbody_monitor.wire.diagnostics import StreamInfo
    from carbody_monitor.wire.report_status import frequency_statuses, message_rates

    rep = SimpleNamespace(channels={"floor": SimpleNamespace(clock={}), "center": SimpleNamespace(clock={}),
                                    "equipment": SimpleNamespace(clock={"stamps_rate_hz": 497.0})})
    stream = {"floor": StreamInfo(2048.0, 256, "block", 0, 1), "center": StreamInfo(2048.0, 1, "imu", 0, 1)}
    rates = message_rates(rep, stream)  # type: ignore[arg-type]
    assert rates == {"floor": 8.0, "center": 2048.0, "equipment": 497.0}  # blocks/s, Imu per sample, fitted
    checks = {"floor": FrequencyCheck(tolerance=0.1)}
    frequency_statuses("/car05", checks, {"floor": 0}, rates, 0.0)
    st = frequency_statuses("/car05", checks, {"floor": 20}, rates, 5.0)[0]  # 4 blocks/s against 8
    assert st.name == "car05/analysis_node: accel/floor frequency" and st.hardware_id == "car05/accel/floor"
    assert (st.level, st.message) == ("WARN", "Frequency too low.")


def test_a_stream_described_after_start_is_not_judged_on_the_seconds_before_it():
    """The monitor reports before the drivers start; their stream is described with its first data: no
    'Frequency too low.' for the window that began before the stream (an alarm bag at every start, onboard)."""
    chk = FrequencyCheck(None, tolerance=0.1, window_size=5)
    levels = []
    for k in range(12):
        if k == 3:
            chk.set_target(2048.0)  # the stream's description and its first messages arrive
        levels.append(chk.report(float(k))[:2])
        if k >= 3:
            chk.tick(2048)
    assert all(level == "OK" for level, _ in levels), levels
    assert levels[3] == ("OK", "Window not filled yet") and levels[-1] == ("OK", "Desired frequency met")
    chk.set_target(2048.0)  # the same target again: the window goes on
    assert chk.report(12.0)[2]["Duration of window (s)"] == "5.000000"


def test_arrivals_jittered_by_the_transport_are_no_warning_at_the_nodes_tolerance():
    """3 × 2048 Hz Imu taken in 0.2 s batches, reported every 1 s ± 30 ms of wall clock, the target fitted from the
    stamps (its last digits move every report): no 'Frequency too low.' at start or later (each one an alarm bag
    onboard), while a stream 15 % slow is still one."""
    import numpy as np

    from carbody_monitor.analysis.params import AnalysisParams

    tol = AnalysisParams().topic_rate_tolerance
    rng = np.random.default_rng(7)
    for rate, want in ((2048.0, {"OK"}), (0.85 * 2048.0, {"WARN"})):
        chk = FrequencyCheck(tolerance=tol)
        levels = []
        for k in range(60):
            t = k + float(rng.uniform(-0.03, 0.03))  # the report's wall-clock time
            chk.count = int(rate * max(0.0, np.floor((t - 3.0) / 0.2) * 0.2))  # the stream from t = 3 s, by takes
            chk.set_target(None if t < 3.0 else 2048.0 * (1 + float(rng.normal(0, 3e-6))))
            levels.append(chk.report(t)[0])
        assert set(levels[:3]) == {"OK"} and set(levels[5:]) == want, levels
        assert len(chk.history) == chk.window_size  # the fitted target's ppm changes did not restart the window


def test_the_first_report_of_a_described_stream_counts_no_events_from_before_it():
    chk = FrequencyCheck(tolerance=0.1)
    chk.count = 1217  # messages already counted when the target becomes known
    chk.set_target(2048.0)
    assert chk.report(10.0)[2]["Events in window"] == "0"


def test_a_rate_status_is_not_read_as_its_channels_status():
    """The demo's watcher reads channel statuses by name: ``accel/floor frequency`` is the topic's rate, not a
    channel named 'floor frequency' (the demo printed three empty such channels)."""
    from carbody_monitor.wire.report_status import frequency_statuses, read_channel

    st = frequency_statuses("/car05", {"floor": FrequencyCheck(tolerance=0.1)}, {"floor": 0}, {"floor": 8.0}, 0.0)[0]
    assert st.name == "car05/analysis_node: accel/floor frequency" and read_channel(st) is None
