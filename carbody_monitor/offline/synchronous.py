"""The 1× vector of a recorded run: synchronous demodulation against the rotor's tachometer reference.

With the rotor angle θ(t) known at every sample (``rotor/<item>``: the angle at each block's first sample
and the frequency), the complex 1× amplitude of a channel is ``V = (2/N) Σ x_n e^{−iθ_n}`` per block,
averaged over the blocks: everything not locked to the rotor (the track response, other machines) averages
out, and the phase of ``V`` against the once-per-rev mark is what field balancing with phase needs
(ISO 21940-14). The block times come from the stream's own description (``accel/stream_info``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from carbody_monitor import contract
from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.offline.bag_stream import stream_info
from carbody_monitor.wire.messages import decode_block, decode_rotor


@dataclasses.dataclass(frozen=True)
class Vector:
    """A run's 1× vector on one channel (m/s², 0-pk, angle against the rotor's mark) and its statistics."""

    value: complex
    rel_std: float
    frequency_hz: float
    blocks: int


def synchronous_vector(path: str, item: str, channel: str, skip_s: float = 10.0) -> Vector:
    """The averaged 1× vector of ``channel`` in the bag ``path``, referenced to ``rotor/<item>``."""
    bag = open_bag(path)
    bag.scan()
    warnings: list[str] = []
    info = stream_info(bag, warnings).get(channel)
    if info is None:
        raise BagError(f"{path}: no accel/stream_info for {channel}: the block times are unknown")
    rotor_t = next((t for t in bag.topics if contract.item_of_rotor_topic(t) == item), None)
    accel_t = next((t for t in bag.topics if contract.channel_of(t) == channel), None)
    if rotor_t is None or accel_t is None:
        raise BagError(f"{path}: needs {contract.rotor_topic(item)} and {contract.accel_topic(channel)} (phase method)")
    refs: dict[int, tuple[float, float]] = {}
    blocks: list[tuple[int, np.ndarray]] = []
    fs = info.sample_rate_hz
    for m in bag.messages([rotor_t, accel_t]):
        if m.topic == rotor_t:
            t, f, angle = decode_rotor(m.data)
            refs[round(t * fs)] = (f, angle)
        elif m.sequence:
            x, _ = decode_block(m.data)
            blocks.append((m.sequence, x))
    t0 = info.block_start_s(info.first_sequence)
    vs, freqs = [], []
    for seq, x in blocks:
        t = info.block_start_s(seq)
        ref = refs.get(round(t * fs))
        if ref is None or t - t0 < skip_s or x.size < 8:
            continue
        f, angle = ref
        theta = angle + 2 * math.pi * f * np.arange(x.size) / fs
        vs.append(2.0 / x.size * np.sum((x - x.mean()) * np.exp(-1j * theta)))
        freqs.append(f)
    if len(vs) < 8:
        raise BagError(f"{path}: only {len(vs)} blocks with a rotor reference after {skip_s:g} s (need 8)")
    v = np.asarray(vs)
    mean = complex(v.mean())
    sem = float(np.std(v) / math.sqrt(v.size))
    return Vector(mean, sem / abs(mean) if abs(mean) > 0 else math.inf, float(np.mean(freqs)), v.size)
