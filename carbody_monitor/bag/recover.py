"""``carbody-monitor bag recover IN OUT``: rebuild a valid bag from the files of a crashed recording.

Every complete record of every ``.mcap`` file is kept (a killed writer loses only its open
chunk); topics, QoS and message definitions come from the files' own schema and channel
records, ``custom_data`` from the metadata record the writer puts at the start of each file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.writer import BagWriter


def recover(src: str | Path, dst: str | Path, compression: str = "zstd") -> dict[str, Any]:
    """Copy every readable message of ``src`` into a new, closed bag ``dst``; returns counts and warnings."""
    bag = open_bag(src)
    n = 0
    with BagWriter(dst, compression=compression, custom_data=bag.custom_data) as w:
        for m in bag.messages():
            if m.topic not in w.topics:
                t = bag.topics[m.topic]
                w.add_topic(m.topic, m.msgtype, t.qos, (t.schema_data.decode("utf-8", "replace"), ""))
            w.write(m.topic, m.log_time_ns, m.data, m.sequence)
            n += 1
    if n == 0:
        raise BagError(f"{src}: nothing recoverable (no complete message)")
    return {
        "messages": n,
        "topics": {t: i.count for t, i in w.topics.items()},
        "lost": bag.loss_report().to_json(),
        "lost_line": bag.loss_report().line(),
        "warnings": bag.warnings,
    }
