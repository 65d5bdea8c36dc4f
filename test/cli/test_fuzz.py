"""Seeded fuzzing of the command line: damaged bags, damaged configs, bad arguments.

Every run must end with exit 0 or 2, never a traceback or an internal error, within 10 s; for a damaged
bag every message is either read or counted as lost (``read + lost == total`` whenever the damage left an
index that can count it), and only the chunks the damage touched lose anything.
"""

from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import pytest
import yaml
from fuzzutil import run
from testpaths import ROOT

SEED = 20261214


def _mutant(small, tmp_path: Path, name: str) -> Path:
    bag, _, _, _ = small
    dst = tmp_path / name
    shutil.copytree(bag, dst)
    return dst


def _info(capsys, bag: Path) -> dict:
    code, out, err = run(capsys, "bag", "info", str(bag), "--json")
    assert code == 0, err
    return json.loads(out)


def _touched(chunks, lo: int, hi: int) -> int:
    return sum(n for a, b, n in chunks if a < hi and lo < b)


def test_byte_flips_and_zeroed_blocks_lose_only_the_chunks_they_touch(small, tmp_path, capsys):
    bag, fname, chunks, total = small
    rng = random.Random(SEED)
    size = (bag / fname).stat().st_size
    for k in range(40):
        dst = _mutant(small, tmp_path, f"m{k}")
        data = bytearray((dst / fname).read_bytes())
        if k % 2 == 0:
            lo = rng.randrange(8, size - 200)
            hi = lo + 1
            data[lo] ^= 1 << rng.randrange(8)
        else:
            lo = rng.randrange(8, size - 200)
            hi = min(lo + rng.randrange(16, 4096), size - 40)
            data[lo:hi] = bytes(hi - lo)
        (dst / fname).write_bytes(bytes(data))
        info = _info(capsys, dst)
        lost = info["lost"]
        if lost["uncounted_regions"] == 0:
            assert info["message_count"] + lost["messages"] == total, (k, lo, hi, lost)
        assert lost["messages"] <= _touched(chunks, lo, hi), (k, lo, hi, lost)
        assert info["message_count"] >= total - _touched(chunks, lo, hi), (k, lo, hi, lost)
        if info["message_count"] < total:
            assert lost["regions"], "a loss is never silent"
        run(capsys, "analyze", str(dst), "--json")


def test_truncations_keep_every_complete_chunk(small, tmp_path, capsys):
    bag, fname, chunks, _ = small
    rng = random.Random(SEED + 1)
    size = (bag / fname).stat().st_size
    for k in range(10):
        cut = rng.randrange(8, size)
        dst = _mutant(small, tmp_path, f"t{k}")
        (dst / "metadata.yaml").unlink()
        (dst / fname).write_bytes((bag / fname).read_bytes()[:cut])
        complete = sum(n for a, b, n in chunks if b <= cut)
        info = _info(capsys, dst)
        assert info["message_count"] >= complete, (cut, info["message_count"], complete)
        code, out, err = run(capsys, "bag", "recover", str(dst), str(tmp_path / f"r{k}"), "--json")
        if code == 0:
            assert json.loads(out)["messages"] == info["message_count"]
        else:
            assert "nothing recoverable" in err


def test_huge_length_fields_and_zero_tails(small, tmp_path, capsys):
    bag, fname, chunks, total = small
    first = chunks[0][0]
    dst = _mutant(small, tmp_path, "huge")
    data = bytearray((dst / fname).read_bytes())
    data[first + 1 : first + 9] = (2**31 - 1).to_bytes(8, "little")
    (dst / fname).write_bytes(bytes(data))
    assert _info(capsys, dst)["message_count"] == total  # the chunk is read by its content
    dst = _mutant(small, tmp_path, "zeros")
    (dst / fname).write_bytes((bag / fname).read_bytes()[: chunks[-1][0] + 100] + bytes(1 << 20))
    info = _info(capsys, dst)
    assert info["message_count"] == sum(n for a, b, n in chunks[:-1]) and info["lost"]["regions"]


def test_special_files_named_mcap(tmp_path, capsys):
    import os

    d = tmp_path / "b"
    d.mkdir()
    os.mkfifo(d / "a.mcap")  # opening a FIFO would wait for a writer forever
    (d / "b.mcap").mkdir()
    code, _, err = run(capsys, "bag", "info", str(d))
    assert code == 2 and "not a regular file" in err


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"hello, this is text\n", "not an MCAP file"),
        (b"\x89PNG\r\n\x1a\n" + bytes(200), "not an MCAP file"),
        (bytes(random.Random(SEED).randrange(256) for _ in range(4096)), "not an MCAP file"),
        (b"", "not an MCAP file"),
    ],
)
def test_files_that_are_not_mcap_are_named_so(tmp_path, capsys, content, fragment):
    d = tmp_path / "b"
    d.mkdir()
    (d / "x.mcap").write_bytes(content)
    for argv in (("bag", "info", str(d)), ("analyze", str(d))):
        code, _, err = run(capsys, *argv)
        assert code == 2 and fragment in err


def _set(path: tuple[str, ...], value):
    """A metadata.yaml mutant that sets one value of the parsed file."""

    def mutate(text: str) -> str:
        data = yaml.safe_load(text)
        node = data["rosbag2_bagfile_information"]
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return yaml.safe_dump(data, sort_keys=False)

    return mutate


METADATA_MUTANTS = {
    "custom_data_int": _set(("custom_data",), 5),
    "custom_data_str": _set(("custom_data",), "x"),
    "rate_list": _set(("custom_data", "carbody_monitor.sample_rate_hz"), [1, 2]),
    "vehicle_int": _set(("custom_data", "carbody_monitor.vehicle_config"), 7),
    "vehicle_nested": _set(("custom_data", "carbody_monitor.vehicle_config"), {"vehicle": {"m_c": 1}}),
    "files_not_list": _set(("relative_file_paths",), 3),
    "escape": _set(("relative_file_paths",), ["../../etc/passwd"]),
    "binary": lambda m: bytes(range(256)) * 4,
    "deep": lambda m: "a: " + "[" * 5000 + "]" * 5000,
    "laughs": lambda m: "a: &a [x,x,x,x,x,x,x,x,x]\n"
    + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)),
    "flipped": lambda m: m.replace("topics_with_message_count:", "topics_with_message_count: [", 1),
}


@pytest.mark.parametrize("name", sorted(METADATA_MUTANTS))
def test_metadata_yaml_mutants(small, tmp_path, capsys, name):
    _, _, _, total = small
    dst = _mutant(small, tmp_path, name)
    meta = dst / "metadata.yaml"
    text = meta.read_text()
    new = METADATA_MUTANTS[name](text)
    if isinstance(new, bytes):
        meta.write_bytes(new)
    else:
        assert new != text, "the mutation must change something"
        meta.write_text(new)
    info = _info(capsys, dst)
    assert info["message_count"] == total  # the messages do not depend on metadata.yaml
    code, _, err = run(capsys, "analyze", str(dst), "--json")
    # what was wrong is said: by info, or (a value only analyze uses, the embedded vehicle config) by analyze
    assert info["warnings"] or (code == 2 and "vehicle_config" in err), (info["warnings"], err)
    run(capsys, "bag", "check", str(dst))  # the rosbag2 rules judge it without a traceback, exit 0 or 2


SHIPPED = (ROOT / "config" / "vehicle.yaml").read_text()


def _line(old: str, new: str) -> bytes:
    """The shipped vehicle.yaml with one line's value replaced (a real file with one mistake)."""
    assert old in SHIPPED, old
    return SHIPPED.replace(old, new, 1).encode("utf-8")


CONFIG_MUTANTS = {
    "latin1": (SHIPPED.replace("# kg, car-body mass", "# kg, caf\xe9").encode("latin-1"), "not UTF-8"),
    "binary": (bytes(range(256)), "not"),
    "deep": (("vehicle: " + "[" * 3000 + "]" * 3000).encode(), "nesting deeper"),
    "overflow": (_line("m_c: 44000.0", "m_c: 1" + "0" * 400), "out of range"),
    "huge_mass": (_line("m_c: 44000.0", "m_c: 1e308"), "out of range"),
    "quoted_number": (_line("m_c: 44000.0", "m_c: '1e3'"), "must be a number"),
    "long_car": (_line("L: 24.275", "L: 1e12"), "out of range"),
    "nan": (_line("k1: 1.4e6", "k1: .nan"), "out of range"),
    "no_speeds": (_line("speeds_kmh: [200.0, 250.0, 300.0, 350.0, 400.0]", "speeds_kmh: []"), "allowed: 1 to 50"),
    "many_speeds": (
        _line("speeds_kmh: [200.0, 250.0, 300.0, 350.0, 400.0]", "speeds_kmh: [" + ", ".join(["300"] * 100000) + "]"),
        "allowed: 1 to 50",
    ),
    "soft_car": (_line("k2: 6.0e5", "k2: 1e-300"), "cannot be assembled|no sound natural"),
    "not_mapping": (b"- 1\n- 2\n", "must be a mapping"),
    "unknown_key": (_line("m_c: 44000.0", "mass: 3"), "unknown key"),
    "billion_laughs": (
        (SHIPPED + "x0: &x0 [a, a, a, a, a, a, a, a, a, a]\n"
         + "".join(f"x{i + 1}: &x{i + 1} [{', '.join(['*x' + str(i)] * 10)}]\n" for i in range(8))).encode(),
        "expands to more than",
    ),
}


@pytest.mark.parametrize("name", sorted(CONFIG_MUTANTS))
def test_config_mutants_give_one_line(tmp_path, capsys, name):
    import re

    content, fragment = CONFIG_MUTANTS[name]
    cfg = tmp_path / "vehicle.yaml"
    cfg.write_bytes(content)
    code, _, err = run(capsys, "dataset", "parked", "--duration", "0.5", "--config", str(cfg), "--out",
                       str(tmp_path / "ds"))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and str(cfg) in lines[0], err
    assert re.search(fragment, lines[0]), lines[0]


ARGUMENTS = [
    ("dataset", "parked", "--out", "{tmp}/a", "--sample-rate", "1e9"),
    ("dataset", "parked", "--out", "{tmp}/a", "--seed", "-1"),
    ("dataset", "parked", "--out", "{tmp}/a", "--duration", "inf"),
    ("dataset", "parked", "--out", "{tmp}/a", "--block-size", "0"),
    ("analyze", "{bag}", "--jobs", "100000"),
    ("analyze", "{bag}", "--jobs", "0"),
    ("analyze", "{bag}", "--jobs", "-1"),
    ("analyze", "{bag}", "--out", "{bag}/metadata.yaml"),
    ("analyze", "{bag}", "--out", "/proc/carbody/x"),
    ("analyze", "{bag}", "--save-baseline", "{tmp}"),
    ("analyze", "/no/such/bag"),
    ("study", "nope", "--out", "{tmp}/s"),
    ("study", "mount", "--out", "/proc/carbody/x"),
    ("demo", "--out", "{bag}/metadata.yaml"),
    ("demo", "--duration", "-5"),
    ("advise", "ventilator_980", "--unbalance-gm", "-5"),
    ("advise", "ventilator_980", "--speeds", "0,900"),
    ("advise", "nope"),
    ("bag", "recover", "{bag}", "/proc/carbody/x"),
    ("bag", "recover", "{bag}", "{bag}"),
    ("bag", "info"),
    ("bag", "frobnicate"),
    ("--jobs",),
]


@pytest.mark.parametrize("argv", ARGUMENTS)
def test_bad_arguments_exit_2_with_one_line(small, tmp_path, capsys, argv):
    bag = small[0]
    args = [a.format(tmp=tmp_path, bag=bag) for a in argv]
    code, _, err = run(capsys, *args)
    assert code == 2
    assert len([ln for ln in err.strip().splitlines() if not ln.startswith("usage:")]) == 1, err


def test_a_chunk_whose_crc_matches_a_half_written_record_is_a_counted_loss(tmp_path, capsys):
    """What a writer interrupted in the middle of adding a message leaves (seen once in CI after SIGINT)."""
    import zlib

    from mcap.data_stream import RecordBuilder
    from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, MessageIndex, Schema

    from carbody_monitor.bag.mcap_scan import MAGIC
    from carbody_monitor.wire.messages import float64_cdr

    inner = RecordBuilder()
    Schema(id=1, name="std_msgs/msg/Float64", encoding="ros2msg", data=b"float64 data").write(inner)
    Channel(id=1, topic="/vehicle/speed", message_encoding="cdr", schema_id=1, metadata={}).write(inner)
    for k in range(3):
        Message(channel_id=1, sequence=k, log_time=k, publish_time=k, data=float64_cdr(80.0)).write(inner)
    good = inner.end()
    records = good + bytes([0x05]) + (40).to_bytes(8, "little") + b"\x01\x00" + bytes(6)  # a half message
    out = RecordBuilder()
    Header(profile="ros2", library="test").write(out)
    Chunk(compression="", data=records, message_start_time=0, message_end_time=3,
          uncompressed_crc=zlib.crc32(records), uncompressed_size=len(records)).write(out)
    MessageIndex(channel_id=1, records=[(k, 0) for k in range(4)]).write(out)  # the index counted 4
    DataEnd(data_section_crc=0).write(out)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(out)
    d = tmp_path / "b"
    d.mkdir()
    (d / "b_0.mcap").write_bytes(MAGIC + out.end() + MAGIC)
    info = _info(capsys, d)
    assert info["message_count"] == 3
    assert info["lost"]["messages"] == 1 and "malformed record" in info["lost"]["regions"][0]["reason"]
