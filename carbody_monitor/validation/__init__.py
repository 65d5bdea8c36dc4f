"""Validation: the monitor judged on data whose truth is known — the figures ``bench/`` prints and the tests assert.

Each figure that does not depend on timing (false alarms per hour, delays in data time, estimate errors,
coverage, peaks found) is computed here once; ``bench/bench_detection.py`` and ``bench/bench_robustness.py``
print them beside their timings, and ``test/validation/test_figures.py`` asserts every one at its target, so a change
of defaults that breaks one fails CI.
"""
