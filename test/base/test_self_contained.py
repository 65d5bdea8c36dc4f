
"""The suite reads nothing outside the repository: no test names a path above the project root."""

from pathlib import Path

from testpaths import ROOT

# spelled in pieces so that this file does not itself match what it looks for
SHARED_PATH = "../" + "sha" + "red"
SHARED_NAME = '"sha' + 'red"'


def test_no_test_reads_the_shared_folder_or_a_parent_of_the_repository():
    offenders = []
    for p in sorted((ROOT / "test").rglob("*.py")):
        text = p.read_text()
        if p.name == Path(__file__).name:
            continue
        if SHARED_PATH in text or SHARED_NAME in text or "parents[2]" in text:
            offenders.append(p.name)
    assert offenders == []


def test_the_vendored_rosbag2_bags_carry_their_licence():
    d = ROOT / "test" / "data" / "rosbag2-test-bags"
    assert (d / "LICENSE.rosbag2").is_file() and (d / "README.md").is_file()
    assert len(list(d.rglob("*.mcap"))) >= 10
