"""Every kind of bag we write decodes the way rosbag2 Jazzy decodes it (rosbag2_rules, a port of its rules).

The checker is itself checked both ways: rosbag2's own bags and a bag of rosbags' v9 writer pass it, and the
faults that make ``ros2 bag info`` fail (a QoS string in a version-9 metadata.yaml, the MCAP record wrapped
in ``rosbag2_bagfile_information``, an unknown rmw policy name, a missing key, a negative count) are found.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer
from testpaths import ROOT

from carbody_monitor.bag.reader import open_bag
from carbody_monitor.bag.recover import recover
from carbody_monitor.bag.rosbag2_rules import check_bag, check_mcap
from carbody_monitor.bag.writer import BagWriter
from carbody_monitor.contract import BLOCK, FLOAT64
from carbody_monitor.offline.dataset import write_dataset
from carbody_monitor.wire.messages import block_cdr, float64_cdr
from carbody_monitor.wire.qos import BLOCK_QOS, IMU_QOS, STREAM_INFO_QOS

ROSBAG2_BAGS = ROOT / "test" / "data" / "rosbag2-test-bags"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_dataset("validation-initial", tmp_path_factory.mktemp("r2") / "vi", duration_s=3.0, seed=2,
                         flush_period_s=1.0)  # chunked as the recorder chunks: a cut file keeps some


def _meta(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())


def _put_meta(bag: Path, data: dict) -> None:
    (bag / "metadata.yaml").write_text(yaml.safe_dump(data, sort_keys=False))


@pytest.mark.parametrize("name", ["talker", "wbag", "cdr_test"])
def test_rosbag2s_own_bags_pass_the_ported_rules(name):
    # their MCAP files come from older rosbag2 writers (no 'rosbag2' record, no topic_type_hash): read rules only
    assert check_bag(ROSBAG2_BAGS / name, as_written=False) == []


def test_a_dataset_bag_reads_and_looks_as_rosbag2_writes_it(dataset):
    assert check_bag(dataset) == []
    meta = _meta(dataset)["rosbag2_bagfile_information"]
    topics = [t["topic_metadata"] for t in meta["topics_with_message_count"]]
    qos = {t["name"]: t["offered_qos_profiles"] for t in topics}
    assert qos["/accel/stream_info"][0]["durability"] == "transient_local"
    assert qos["/accel/floor"][0]["reliability"] == "reliable"


@pytest.mark.parametrize("shipped", sorted(p.name for p in (ROOT / "bags").iterdir() if p.is_dir()))
def test_the_shipped_bags_pass(shipped):
    assert check_bag(ROOT / "bags" / shipped) == []


def test_a_recovered_bag_passes(dataset, tmp_path):
    crashed = tmp_path / "crashed"
    shutil.copytree(dataset, crashed)
    (crashed / "metadata.yaml").unlink()
    f = next(crashed.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: f.stat().st_size * 2 // 3])  # cut inside the data section
    res = recover(crashed, tmp_path / "fixed")
    assert res["messages"] > 0
    assert check_bag(tmp_path / "fixed") == []


def test_split_zstd_bag_with_imu_qos_passes(tmp_path):
    rng = np.random.default_rng(4)
    with BagWriter(tmp_path / "s", compression="zstd", split_duration_s=0.5) as w:
        w.add_topic("/car01/accel/floor", BLOCK, [IMU_QOS, BLOCK_QOS])
        w.add_topic("/car01/accel/center", BLOCK, [BLOCK_QOS])
        w.add_topic("/car01/vehicle/speed", FLOAT64, [])
        for i in range(40):
            t = 1_000_000_000 + i * 125_000_000
            w.write("/car01/accel/floor", t, block_cdr(rng.standard_normal(256).astype(np.float32)), i)
            w.write("/car01/accel/center", t, block_cdr(rng.standard_normal(256).astype(np.float32)), i)
            w.write("/car01/vehicle/speed", t, float64_cdr(80.0))
    assert len(list((tmp_path / "s").glob("*.mcap"))) >= 5
    assert check_bag(tmp_path / "s") == []


def test_the_same_messages_from_rosbags_v9_writer_pass(dataset, tmp_path):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    zero = QosTime(0, 0)
    latched = Qos(
        QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
        zero, zero, QosLiveliness.AUTOMATIC, zero, False,
    )
    ours = open_bag(dataset)
    out = tmp_path / "rosbags9"
    with RosbagsWriter(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for name, t in ours.scan().items():
            conns[name] = w.add_connection(name, t.msgtype, typestore=store, offered_qos_profiles=[latched])
        n = 0
        for m in ours.messages():
            w.write(conns[m.topic], m.log_time_ns, m.data)
            n += 1
    assert check_bag(out, as_written=False) == []
    assert sum(t.count for t in open_bag(out).scan().values()) == n


# ------------------------------------------------------------------ the checker finds what rosbag2 refuses
def test_a_qos_string_in_a_version_9_metadata_yaml_is_refused(dataset, tmp_path):
    bag = tmp_path / "b"
    shutil.copytree(dataset, bag)
    data = _meta(bag)
    t = data["rosbag2_bagfile_information"]["topics_with_message_count"][0]["topic_metadata"]
    t["offered_qos_profiles"] = yaml.safe_dump(t["offered_qos_profiles"])  # what version 0.1 wrote
    _put_meta(bag, data)
    problems = check_bag(bag)
    assert len(problems) == 1 and "offered_qos_profiles" in problems[0] and "sequence" in problems[0]


def test_the_previous_formats_wrapped_mcap_record_is_refused():
    old = ROOT / "test" / "data" / "previous-format" / "validation-initial"
    problems = check_mcap(next(old.glob("*.mcap")))[0]
    assert any("rosbag2.serialized_metadata" in p and "version: missing" in p for p in problems), problems
    assert any("registered" in p for p in problems)  # and it registered the schema once per topic


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda i, q: q.__setitem__("reliability", "reliable_ish"), "reliability: 'reliable_ish'"),
        (lambda i, q: q.pop("lifespan"), "lifespan: missing"),
        (lambda i, q: q.__setitem__("depth", "ten"), "depth: 'ten' is not an int"),
        (lambda i, q: q.__setitem__("avoid_ros_namespace_conventions", "maybe"), "is not a bool"),
        (lambda i, q: i.__setitem__("message_count", -1), "message_count: '-1' is not an uint64"),
        (lambda i, q: i.pop("ros_distro"), "ros_distro: missing"),
        (lambda i, q: i.__setitem__("relative_file_paths", "vi_0.mcap"), "relative_file_paths: a scalar"),
        (lambda i, q: i["files"][0].pop("duration"), "duration: missing"),
        (lambda i, q: i.__setitem__("custom_data", {"k": {"nested": 1}}), "custom_data.k: a map"),
    ],
)
def test_each_decode_rule_can_fail(dataset, tmp_path, edit, fragment):
    bag = tmp_path / "b"
    shutil.copytree(dataset, bag)
    data = _meta(bag)
    info = data["rosbag2_bagfile_information"]
    edit(info, info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"][0])
    _put_meta(bag, data)
    problems = check_bag(bag)
    assert any(fragment in p for p in problems), problems


def test_counts_and_channels_must_agree_with_the_mcap_files(dataset, tmp_path):
    bag = tmp_path / "b"
    shutil.copytree(dataset, bag)
    data = _meta(bag)
    info = data["rosbag2_bagfile_information"]
    info["message_count"] += 1
    info["topics_with_message_count"].pop()
    _put_meta(bag, data)
    text = "\n".join(check_bag(bag))
    assert "but the MCAP statistics count" in text and "but the MCAP channels are" in text


def test_a_channel_qos_that_is_not_a_yaml_sequence_is_refused(tmp_path):
    f = tmp_path / "x.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
        w.register_channel("/s", "cdr", sid, {"offered_qos_profiles": "history: keep_last", "topic_type_hash": ""})
        w.add_metadata("rosbag2", {"serialized_metadata": ""})
        w.finish()
    problems = check_mcap(f)[0]
    assert any("channel /s" in p and "sequence" in p for p in problems), problems
    with open(f, "rb") as fh:  # the file itself is sound MCAP: only the rosbag2 rule rejects it
        assert make_reader(fh).get_summary() is not None


def test_stream_info_is_recorded_latched(dataset):
    assert open_bag(dataset).scan()["/accel/stream_info"].qos == [STREAM_INFO_QOS]
