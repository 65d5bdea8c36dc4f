"""Bag writing and reading: round trip, rosbag2's own bags, ROS and mcap_ros2 decoding, bad input."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from testpaths import PREVIOUS_FORMAT, ROSBAG2_BAGS

from carbody_monitor.bag.errors import BagError
from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import BLOCK, BLOCK_SIZE, FLOAT64
from carbody_monitor.offline.dataset import write_dataset
from carbody_monitor.wire.messages import block_cdr, decode_block, float64_cdr
from carbody_monitor.wire.qos import Qos, dump_profiles, parse_profiles


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_dataset("validation-initial", tmp_path_factory.mktemp("ds") / "vi", duration_s=12.0, seed=3,
                         flush_period_s=1.0)  # chunked as the recorder chunks: a cut file keeps some


def test_round_trip_split_and_metadata(tmp_path):
    rng = np.random.default_rng(0)
    blocks = [rng.standard_normal(256).astype(np.float32) for _ in range(300)]
    with BagWriter(tmp_path / "b", compression="zstd", split_duration_s=1.0, custom_data={"k": "v"}) as w:
        w.add_topic("/accel/floor", BLOCK, [Qos(depth=7, reliability="best_effort")])
        w.add_topic("/vehicle/speed", FLOAT64)
        for i, b in enumerate(blocks):
            w.write("/accel/floor", 1_000_000_000 + i * 125_000_000 // 10, block_cdr(b), sequence=i + 1)
            w.write("/vehicle/speed", 1_000_000_000 + i * 12_500_000, float64_cdr(83.3))
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["ros_distro"] == "jazzy"
    assert meta["message_count"] == 600 and len(meta["relative_file_paths"]) == len(meta["files"]) >= 3
    assert meta["custom_data"]["k"] == "v"
    topic = next(t for t in meta["topics_with_message_count"] if t["topic_metadata"]["name"] == "/accel/floor")
    assert topic["message_count"] == 300
    assert isinstance(topic["topic_metadata"]["offered_qos_profiles"], list)  # v9: a YAML sequence of QoS maps
    assert parse_profiles(topic["topic_metadata"]["offered_qos_profiles"])[0].reliability == "best_effort"
    assert topic["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    bag = open_bag(tmp_path / "b")
    got = [m for m in bag.messages() if m.topic == "/accel/floor"]
    assert [m.sequence for m in got] == list(range(1, 301))
    for m, b in zip(got, blocks, strict=True):
        x, declared = decode_block(m.data)
        assert declared == 256
        np.testing.assert_array_equal(x, b)
    assert bag.custom_data["k"] == "v" and bag.warnings == []


def test_qos_round_trip_and_numeric_form():
    q = [Qos(depth=3, reliability="best_effort", durability="transient_local", deadline_ns=1_500_000_000)]
    assert parse_profiles(dump_profiles(q)) == q
    old = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  liveliness: 1"
    assert parse_profiles(old)[0].reliability == "reliable" and parse_profiles(old)[0].durability == "volatile"


@pytest.mark.parametrize(
    ("name", "count", "version"),
    [("talker", 20, 4), ("wbag", 6074, 4), ("multiple_files", 3177, None), ("cdr_test", 7, 7)],
)
def test_reads_rosbag2_written_bags(name, count, version):
    bag = open_bag(ROSBAG2_BAGS / name)
    assert sum(1 for _ in bag.messages()) == count
    assert bag.version == version
    if name == "multiple_files":
        assert "missing" in bag.warnings[0] and len(bag.files) == 3


def test_dataset_is_deterministic_for_a_seed(tmp_path):
    a = write_dataset("parked", tmp_path / "a", duration_s=3.0, seed=5)
    b = write_dataset("parked", tmp_path / "b", duration_s=3.0, seed=5)
    c = write_dataset("parked", tmp_path / "c", duration_s=3.0, seed=6)
    assert (a / "a_0.mcap").read_bytes() != (c / "c_0.mcap").read_bytes()
    ma = [m.data for m in open_bag(a).messages()]
    assert ma == [m.data for m in open_bag(b).messages()]


@pytest.mark.ros
def test_every_message_decodes_with_ros_typesupport_and_mcap_ros2(dataset):
    code = (
        "import importlib, sys\n"
        "from rclpy.serialization import deserialize_message\n"
        "from carbody_monitor.bag.reader import open_bag\n"
        f"bag = open_bag({str(dataset)!r})\n"
        "n = 0\n"
        "for m in bag.messages():\n"
        "    pkg, _, name = m.msgtype.partition('/msg/')\n"
        "    cls = getattr(importlib.import_module(pkg + '.msg'), name)\n"
        "    msg = deserialize_message(m.data, cls)\n"
        "    n += 1\n"
        f"    if m.topic == '/accel/floor': assert len(msg.data) == {BLOCK_SIZE}\n"
        "    if m.topic == '/accel/floor': assert msg.layout.dim[0].label == 'samples'\n"
        "print(n)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(res.stdout) == sum(open_bag(dataset).declared_counts().values()) > 150  # every message
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    n = 0
    with open(dataset / f"{dataset.name}_0.mcap", "rb") as f:
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            n += 1
            if channel.topic == "/vehicle/speed":
                assert decoded.data == pytest.approx(300 / 3.6)
    assert n == int(res.stdout)


def test_truncated_bag_reads_what_is_complete(dataset, tmp_path):
    src = dataset / f"{dataset.name}_0.mcap"
    cut = tmp_path / "cut"
    cut.mkdir()
    data = src.read_bytes()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    bag = open_bag(cut)
    n = sum(1 for _ in bag.messages())
    full = sum(1 for _ in open_bag(dataset).messages())
    assert 0 < n < full
    assert any("truncated" in w for w in bag.warnings)


@pytest.mark.parametrize("case", ["missing", "not_a_bag", "empty_folder", "garbage_mcap", "bad_metadata"])
def test_bad_paths_give_one_line_errors_or_warnings(case, tmp_path, dataset):
    p = tmp_path / case
    if case == "missing":
        with pytest.raises(BagError, match="no such file"):
            open_bag(p)
        return
    if case == "not_a_bag":
        p.write_text("hello")
        with pytest.raises(BagError, match="not a bag"):
            open_bag(p)
        return
    p.mkdir()
    if case == "empty_folder":
        with pytest.raises(BagError, match="not a bag"):
            open_bag(p)
        return
    if case == "garbage_mcap":
        (p / "x.mcap").write_bytes(b"\x00" * 100)
        with pytest.raises(BagError, match="not an MCAP file"):
            list(open_bag(p).messages())
        return
    shutil.copy(dataset / f"{dataset.name}_0.mcap", p / "x.mcap")
    (p / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    bag = open_bag(p)
    assert "malformed" in bag.warnings[0] and sum(1 for _ in bag.messages()) > 0


def test_split_by_size(tmp_path):
    with BagWriter(tmp_path / "s", split_size_bytes=200_000) as w:
        w.add_topic("/accel/floor", BLOCK)
        for i in range(600):
            w.write("/accel/floor", 1_000_000_000 + i * 1_000_000, block_cdr(np.full(256, i, dtype=np.float32)))
    files = sorted((tmp_path / "s").glob("*.mcap"))
    assert len(files) >= 3 and all(f.stat().st_size < 300_000 for f in files)
    got = [decode_block(m.data)[0][0] for m in open_bag(tmp_path / "s").messages()]
    assert got == list(range(600))


def test_scan_from_summaries_matches_a_full_read_and_keeps_custom_data(dataset):
    single = dataset / f"{dataset.name}_0.mcap"  # a bare .mcap file: custom_data only in the file
    fast = open_bag(single)
    fast.scan()
    full = open_bag(single)
    for _ in full.messages():
        pass
    assert {t: (m.msgtype, m.count) for t, m in fast.topics.items()} == {
        t: (m.msgtype, m.count) for t, m in full.topics.items()
    }
    assert fast.sample_rate_hz() == 2048.0 and "carbody_monitor.vehicle_config" in fast.custom_data


def test_bags_of_the_previous_format_still_read_and_analyse():
    """A bag of version 0.1 before accel/stream_info (rate in custom_data, items embedded in full; QoS as a string,
    the MCAP rosbag2 record wrapped): test/data/previous-format/validation-initial, the old bags/ copy."""
    from carbody_monitor.offline.analyze import analyze_bag

    bag = PREVIOUS_FORMAT / "validation-initial"
    r = analyze_bag(str(bag))
    assert r.sample_rate_source == "custom_data" and r.params.sample_rate_hz == 2048.0
    it = r.report.items["ventilator_980"]
    assert abs(it.frequency_hz - 37.5) < 0.25 and it.estimate is not None
    assert abs(it.estimate.unbalance_gm - 10.0) <= 2 * it.estimate.std_gm  # the bag's 10 g*m ventilator


def test_a_killed_writer_loses_at_most_one_flush_period_of_message_time(tmp_path):
    """What a SIGKILL leaves is the file as it is on disk: every chunk older than one flush period of message
    time is in it, whole (the rule the recorder's kill tests rely on)."""
    import shutil

    from carbody_monitor.bag.errors import BagError
    from carbody_monitor.bag.writer import BagWriter
    from carbody_monitor.contract import FLOAT64
    from carbody_monitor.wire.messages import float64_cdr

    rng = np.random.default_rng(5)
    flush_s, step_ns = 0.5, 10_000_000  # 100 messages a second of message time
    for trial in range(10):
        w = BagWriter(tmp_path / f"w{trial}", flush_period_s=flush_s)
        w.add_topic("/x", FLOAT64)
        n = int(rng.integers(20, 400))
        for k in range(n):
            w.write("/x", k * step_ns, float64_cdr(float(k)), k + 1)
        killed = tmp_path / f"killed{trial}"
        killed.mkdir()
        shutil.copy(w.path / w.files[-1].path, killed / "killed_0.mcap")  # the file as the kill leaves it
        w.close()
        try:
            got = [(m.log_time_ns, m.sequence) for m in open_bag(killed).messages(["/x"])]
        except BagError:  # killed before its first flush: not even the MCAP header is on disk yet
            got = []
        assert [q for _, q in got] == list(range(1, len(got) + 1))  # a whole prefix, no hole
        last_written = (n - 1) * step_ns * 1e-9
        last_kept = got[-1][0] * 1e-9 if got else -step_ns * 1e-9
        assert last_written - last_kept <= flush_s + step_ns * 1e-9, (n, last_written, last_kept)
