"""The event archive's folder on disk: its closed bags oldest first, its state file, its repair after a kill.

:class:`~carbody_monitor.onboard.events.EventArchive` decides what to keep; this module knows where it is: bag
folders named ``<kind>_<start s>_<n>`` (so names sort by start time), ``archive_state.yaml`` written
atomically, and an interrupted bag (a folder without ``metadata.yaml``) rebuilt from its flushed chunks or
removed.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from carbody_monitor import yaml_input
from carbody_monitor.bag.errors import BagError

STATE_FILE = "archive_state.yaml"


def size_of(path: Path) -> int:
    """Bytes on disk of a bag folder (apparent sizes of its files)."""
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


class ArchiveFolder:
    """The folder ``root`` (created when missing)."""

    def __init__(self, root: str | Path, log: Callable[[str], None]) -> None:
        self.root = Path(root)
        self.log = log
        self.root.mkdir(parents=True, exist_ok=True)
        self.recovered = 0
        self.unrecoverable = 0

    def bags(self, kind: str | None = None) -> list[Path]:
        """Closed bags, oldest first (names sort by start time: ``<kind>_<start s>_<n>``)."""
        out = []
        for p in self.root.iterdir():
            if not p.is_dir() or not (p / "metadata.yaml").is_file():
                continue
            k = p.name.split("_", 1)[0]
            if kind is None or k == kind:
                out.append(p)
        return sorted(out, key=lambda p: (p.name.split("_")[1:], p.name))

    def load_state(self) -> dict[str, Any]:
        path = self.root / STATE_FILE
        if not path.is_file():
            return {}
        doc = yaml_input.read(path)
        return doc if isinstance(doc, dict) else {}

    def save_state(self, state: dict[str, Any]) -> None:
        tmp = self.root / (STATE_FILE + ".tmp")
        tmp.write_text(yaml.safe_dump(state))
        tmp.replace(self.root / STATE_FILE)

    def repair(self, compression: str) -> None:
        """Rebuild or remove a bag a kill left without ``metadata.yaml``; drop half-made rebuilds."""
        from carbody_monitor.bag.recover import recover

        for p in sorted(self.root.iterdir()):
            if not p.is_dir() or (p / "metadata.yaml").is_file():
                continue
            if p.name.endswith(".rebuild"):
                shutil.rmtree(p)
                continue
            tmp = p.with_name(p.name + ".rebuild")
            try:
                recover(p, tmp, compression=compression)
            except (BagError, OSError) as exc:
                shutil.rmtree(tmp, ignore_errors=True)
                shutil.rmtree(p)
                self.unrecoverable += 1
                self.log(f"removed {p.name}: nothing readable ({exc})")
                continue
            shutil.rmtree(p)
            tmp.rename(p)
            self.recovered += 1
            self.log(f"recovered {p.name} after an interrupted recording")

    def delete(self, bag: Path) -> int:
        """Delete one bag; returns the bytes it held."""
        size = size_of(bag)
        shutil.rmtree(bag)
        return size
