"""A data logger's file as named columns: CSV (any delimiter, header or none), NPZ and WAV.

:func:`read_table` gives every column as float64 — a cell that is no number is NaN, so the importer counts
and lists the rows it could not read (:meth:`Table.unreadable`), never drops them silently — and the sample
rate a WAV file declares. Columns are addressed by header name or 0-based index (:meth:`Table.column`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from carbody_monitor.errors import ConfigError

Array = NDArray[np.float64]
FORMATS = ("csv", "npz", "wav")
MAX_LISTED = 5  #: unreadable lines quoted in a report


class TableError(ConfigError):
    """A file that cannot be read as a table, or a column it does not have (one line)."""


@dataclasses.dataclass
class Table:
    """Named columns of equal length (a cell that is no number is NaN); ``lines`` are the rows' 1-based line
    numbers in a text file."""

    path: Path
    names: list[str]
    data: dict[str, Array]
    lines: NDArray[np.int64] | None = None
    sample_rate_hz: float | None = None  # what the file itself declares (WAV)

    @property
    def rows(self) -> int:
        return next(iter(self.data.values())).size if self.data else 0

    def column(self, key: str, what: str) -> Array:
        """The column named ``key`` (or at 0-based index ``key``); ``what`` names the option for the error."""
        if key in self.data:
            return self.data[key]
        if re.fullmatch(r"\d+", key) and int(key) < len(self.names):
            return self.data[self.names[int(key)]]
        raise TableError(f"{self.path}: {what} {key!r}: no such column (columns: "
                         f"{', '.join(f'{i}={n}' for i, n in enumerate(self.names))})")

    def unreadable(self, bad: NDArray[np.bool_]) -> str:
        """The rows ``bad`` marks, for a report ('' when none)."""
        rows = np.flatnonzero(bad)
        if not rows.size:
            return ""
        where = self.lines[rows] if self.lines is not None else rows
        listed = ", ".join(str(int(r)) for r in where[:MAX_LISTED])
        more = f" and {rows.size - MAX_LISTED} more" if rows.size > MAX_LISTED else ""
        kind = "line" if self.lines is not None else "row"
        return f"{rows.size} rows with a value that is no number ({kind} {listed}{more})"


def read_table(path: str | Path) -> Table:
    """Read a CSV, NPZ or WAV file (by its suffix); a one-line :class:`TableError` when it cannot be."""
    p = Path(path)
    kind = p.suffix.lower().lstrip(".")
    if kind not in FORMATS:
        raise TableError(f"{p}: format {p.suffix or '(none)'!r} (allowed: .csv, .npz, .wav)")
    if not p.is_file():
        raise TableError(f"{p}: no such file")
    try:
        if kind == "npz":
            return _npz(p)
        if kind == "wav":
            return _wav(p)
        return _csv(p)
    except (OSError, ValueError, EOFError) as exc:
        raise TableError(f"{p}: cannot be read as {kind.upper()} ({exc})") from None


def _npz(p: Path) -> Table:
    with np.load(p, allow_pickle=False) as z:
        data = {}
        for k in z.files:
            a = np.asarray(z[k])
            if a.ndim == 2 and 1 in a.shape:
                a = a.ravel()
            if a.ndim != 1 or not np.issubdtype(a.dtype, np.number):
                continue  # not a column (a scalar, an image, text): not offered
            data[k] = a.astype(np.float64)
    if not data:
        raise TableError(f"{p}: no numeric 1-D array in the archive")
    lengths = {k: a.size for k, a in data.items()}
    n = max(lengths.values())
    data = {k: a for k, a in data.items() if a.size == n}  # a key of another length (metadata) is left out
    return Table(p, list(data), data)


def _wav(p: Path) -> Table:
    from scipy.io import wavfile

    rate, x = wavfile.read(p)
    x = np.asarray(x)
    cols = x.reshape(x.shape[0], -1).astype(np.float64)
    names = [str(i) for i in range(cols.shape[1])]
    return Table(p, names, {n: cols[:, i] for i, n in enumerate(names)}, sample_rate_hz=float(rate))


def _split(line: str, delim: str | None) -> list[str]:
    return [c.strip() for c in (line.split(delim) if delim else line.split())]


def _number(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return math.nan


def _csv(p: Path) -> Table:
    with open(p, encoding="utf-8", errors="replace") as f:
        text = f.read().splitlines()
    lines = [(i + 1, ln) for i, ln in enumerate(text) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise TableError(f"{p}: no data rows")
    first = lines[0][1]
    delim = next((d for d in (",", ";", "\t") if d in first), None)
    head = _split(first, delim)
    header = any(math.isnan(_number(c)) for c in head)
    names = [h or str(i) for i, h in enumerate(head)] if header else [str(i) for i in range(len(head))]
    body = lines[1:] if header else lines
    ncol = len(names)
    out = np.full((len(body), ncol), np.nan)
    for r, (_, ln) in enumerate(body):
        vals = [_number(c) for c in _split(ln, delim)[:ncol]]  # a missing cell stays NaN
        out[r, : len(vals)] = vals
    numbers = np.array([n for n, _ in body], dtype=np.int64)
    return Table(p, names, {n: out[:, i] for i, n in enumerate(names)}, numbers)
