"""What could not be read of a bag: the damaged regions of its files and the messages they held, per topic."""

from __future__ import annotations

import dataclasses
from typing import Any


@dataclasses.dataclass(frozen=True)
class FileLoss:
    """A damaged region of one file of the bag: where, why, and the messages per topic it held."""

    file: str
    offset: int  # < 0: not a region of a file but a count that does not match (see describe)
    length: int
    reason: str
    topics: dict[str, int]
    counted: bool  # False: no index says how many messages the region held

    @property
    def total(self) -> int:
        return sum(self.topics.values())

    def describe(self) -> str:
        what = ", ".join(f"{t} {n}" for t, n in sorted(self.topics.items())) if self.topics else "no messages"
        if not self.counted:
            held = "lost an unknown number of messages (no index)"
        else:
            held = f"lost {self.total} messages ({what})"
        if self.offset < 0:  # no region of a file: a count that does not match (metadata.yaml against the files)
            return f"{self.file}: {self.reason}; {held}"
        return f"{self.file}: bytes {self.offset}..{self.offset + self.length}: {self.reason}; {held}"

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"messages": self.total if self.counted else None}


@dataclasses.dataclass(frozen=True)
class LossReport:
    """What could not be read of a bag.

    ``messages`` counts the messages known lost (per topic in ``by_topic``); ``uncounted_regions`` the
    damaged regions whose message count no index gives (a killed writer's open chunk, a damaged file
    without summary); ``regions`` lists every one with file, byte range and reason; ``undecodable`` the
    messages read whole that did not decode (per topic, filled by the analysis that decoded them).
    """

    messages: int = 0
    by_topic: dict[str, int] = dataclasses.field(default_factory=dict)
    uncounted_regions: int = 0
    regions: tuple[FileLoss, ...] = ()
    undecodable: dict[str, int] = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "messages": self.messages,
            "by_topic": dict(self.by_topic),
            "uncounted_regions": self.uncounted_regions,
            "regions": [r.to_json() for r in self.regions],
            "undecodable": dict(self.undecodable),
        }

    def line(self) -> str:
        """One line for the text outputs: ``lost: nothing (every CRC checked)`` or what and where."""
        if not self.regions:
            return "lost: nothing (every CRC checked)"
        topics = ", ".join(f"{t} {n}" for t, n in sorted(self.by_topic.items()))
        unknown = f"; {self.uncounted_regions} damaged region(s) of unknown content" if self.uncounted_regions else ""
        return f"lost: {self.messages} messages ({topics or 'none counted'}){unknown}"
