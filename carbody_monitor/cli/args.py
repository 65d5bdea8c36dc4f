"""Argument types of the ``carbody-monitor`` command: every number bounded, every output path checked first.

Each factory returns an ``argparse`` type: a bad value is refused while the arguments are parsed, before
any work, with one line naming the argument, the value and the allowed range (exit 2).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any


def number(lo: float, hi: float, *, integer: bool = False, lo_open: bool = False) -> Callable[[str], float]:
    """A number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); an integer with ``integer``."""
    left = "(" if lo_open else "["
    shown = (f"{int(lo)}", f"{int(hi)}") if integer else (f"{lo:g}", f"{hi:g}")
    allowed = f"allowed: {'integer ' if integer else ''}{left}{shown[0]}, {shown[1]}]"

    def convert(text: str) -> float:
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            kind = 'an integer' if integer else 'a number'
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind} ({allowed})") from None
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range ({allowed})")
        return v

    return convert


def integer(lo: int, hi: int) -> Callable[[str], int]:
    """An integer in ``[lo, hi]``."""
    conv = number(lo, hi, integer=True)
    return lambda text: int(conv(text))


def _path_checked(convert: Callable[[str], Path]) -> Callable[[str], Path]:
    """A path argument whose check itself fails on the system (a name over NAME_MAX or PATH_MAX, a symlink
    loop, a folder that cannot be listed) is refused like any other bad value: one line, exit 2."""

    def checked(text: str) -> Path:
        try:
            return convert(text)
        except OSError as exc:
            why = exc.strerror or type(exc).__name__
            raise argparse.ArgumentTypeError(f"{text[:80]}{'...' if len(text) > 80 else ''}: {why}") from None

    checked.__name__ = convert.__name__
    checked.__doc__ = convert.__doc__
    return checked


def _writable_parent(p: Path) -> Path:
    parent = p.parent if str(p.parent) else Path(".")
    while not parent.exists():  # the nearest existing ancestor decides whether it can be created
        if parent.parent == parent:
            break
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{p}: cannot be created ({parent} is not a writable folder)")
    return parent


@_path_checked
def output_dir(text: str) -> Path:
    """A folder to write into: an existing writable folder, or one that is created now."""
    p = Path(text)
    if p.exists():
        if not p.is_dir():
            raise argparse.ArgumentTypeError(f"{p}: exists and is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"{p}: folder is not writable")
        return p
    return _create(p, keep=True)


def _create(p: Path, keep: bool) -> Path:
    """Create the folder ``p`` now (``keep``) or only probe that it can be (a writable-looking /proc says yes
    to access(), only trying is sure)."""
    _writable_parent(p)
    try:
        p.mkdir(parents=True)
        if not keep:
            p.rmdir()
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{p}: cannot create the folder ({exc.strerror})") from None
    return p


@_path_checked
def new_folder(text: str) -> Path:
    """A folder that will be created by the command (a bag): must not exist, or be an empty folder."""
    p = Path(text)
    if p.exists():
        if not p.is_dir() or any(p.iterdir()):
            raise argparse.ArgumentTypeError(f"{p}: already exists (give a new folder)")
        if not os.access(p, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"{p}: folder is not writable")
        return p
    return _create(p, keep=False)


@_path_checked
def output_file(text: str) -> Path:
    """A file to write (replaced if it exists): not a folder, in a writable folder."""
    p = Path(text)
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{p}: is a folder (give a file name)")
    if p.exists() and not os.access(p, os.W_OK):
        raise argparse.ArgumentTypeError(f"{p}: file is not writable")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{p}: cannot be written ({parent} is not a writable folder)")
    existed = p.exists()
    try:  # the sure test: open it as the command will (appending, so that nothing is lost yet)
        with open(p, "a"):
            pass
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{p}: cannot be written ({exc.strerror})") from None
    if not existed:
        p.unlink()
    return p


@_path_checked
def existing_path(text: str) -> Path:
    """A file or folder that must exist (a bag)."""
    p = Path(text)
    if not p.exists():
        raise argparse.ArgumentTypeError(f"{p}: no such file or folder")
    return p


@_path_checked
def existing_file(text: str) -> Path:
    """A file that must exist and be readable."""
    p = Path(text)
    if not p.is_file():
        raise argparse.ArgumentTypeError(f"{p}: no such file")
    if not os.access(p, os.R_OK):
        raise argparse.ArgumentTypeError(f"{p}: not readable")
    return p


def parsed(parse: Callable[[str], Any]) -> Callable[[str], Any]:
    """An argument type from a parser that raises ValueError with a one-line message naming what is allowed."""

    def convert(text: str) -> Any:
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def topic_role(text: str) -> str:
    """``ROLE=TOPIC[:AXIS]`` (checked now; kept as text for the ``topics`` parameter)."""
    from carbody_monitor.contract import parse_topic_role

    parsed(parse_topic_role)(text)
    return text


def time_window(text: str) -> tuple[float, float]:
    """``START:END`` in seconds, 0 <= START < END (END may be empty: to the end)."""
    start, sep, end = text.partition(":")
    allowed = "allowed: START:END seconds with 0 <= START < END, e.g. 60:300 or 60:"
    try:
        lo = float(start) if start.strip() else 0.0
        hi = float(end) if end.strip() else math.inf
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a window ({allowed})") from None
    if not sep or not (math.isfinite(lo) and 0 <= lo < hi) or math.isnan(hi):
        raise argparse.ArgumentTypeError(f"{text!r} is not a window ({allowed})")
    return lo, hi
