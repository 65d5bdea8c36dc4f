"""``carbody-monitor bag info``: topics, types, counts, duration, sample rate of any rosbag2 MCAP bag."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from carbody_monitor.bag.reader import open_bag


def bag_info(path: str | Path) -> dict[str, Any]:
    """A summary of the bag (reads every file once; works on truncated files)."""
    bag = open_bag(path)
    first = last = None
    n = 0
    for m in bag.messages():
        n += 1
        first = m.log_time_ns if first is None else min(first, m.log_time_ns)
        last = m.log_time_ns if last is None else max(last, m.log_time_ns)
    return {
        "path": str(bag.path),
        "files": [str(f.name) for f in bag.files],
        "version": bag.version,
        "message_count": n,
        "start_ns": first,
        "duration_s": ((last - first) * 1e-9) if first is not None and last is not None else 0.0,
        "sample_rate_hz": bag.sample_rate_hz(),
        "topics": [
            {"name": t.name, "type": t.msgtype, "count": t.count, "qos": [q.reliability for q in t.qos]}
            for t in sorted(bag.topics.values(), key=lambda t: t.name)
        ],
        "custom_data": {k: v for k, v in bag.custom_data.items() if k != "carbody_monitor.vehicle_config"},
        "lost": bag.loss_report().to_json(),
        "warnings": bag.warnings,
    }


def format_info(info: dict[str, Any]) -> str:
    lines = [
        f"bag:          {info['path']}",
        f"files:        {', '.join(info['files'])}",
        f"version:      {info['version'] if info['version'] is not None else '(no metadata.yaml)'}",
        f"duration:     {info['duration_s']:.3f} s",
        f"messages:     {info['message_count']}",
        f"sample rate:  {info['sample_rate_hz']:g} Hz" if info["sample_rate_hz"] else "sample rate:  (not recorded)",
        "topics:",
    ]
    w = max((len(t["name"]) for t in info["topics"]), default=10)
    for t in info["topics"]:
        lines.append(f"  {t['name']:<{w}}  {t['type']:<36} {t['count']:>9} msgs  {'/'.join(t['qos']) or '-'}")
    for k, v in info["custom_data"].items():
        lines.append(f"custom_data:  {k} = {v}")
    lost = info["lost"]
    if lost["regions"]:
        unknown = f", and {lost['uncounted_regions']} region(s) of unknown content" if lost["uncounted_regions"] else ""
        lines.append(f"lost:         {lost['messages']} messages in {len(lost['regions'])} damaged region(s){unknown}")
    else:
        lines.append("lost:         nothing (every CRC checked)")
    lines += [f"warning:      {w_}" for w_ in info["warnings"]]
    return "\n".join(lines)
