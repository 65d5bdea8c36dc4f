"""Shared by the fuzz tests: the CLI run with a guard against a hang."""

from __future__ import annotations

import signal

from carbody_monitor import cli

HANG_GUARD_S = 120  #: only against a hang: what bounds a run is what it reads, never a clock


def _hung(signum, frame):
    raise AssertionError(f"a run did not end within {HANG_GUARD_S} s (a hang)")


def run(capsys, *argv: object) -> tuple[int, str, str]:
    """The command in-process (arguments as text): its exit status, stdout and stderr; never a traceback."""
    old = signal.signal(signal.SIGALRM, _hung)
    signal.alarm(HANG_GUARD_S)
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    out, err = capsys.readouterr()
    assert code in (0, 2), (argv, code, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    return code, out, err
