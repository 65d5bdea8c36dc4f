"""Argument types of the CLI: numbers bounded with their range named, output paths checked before any work."""

from __future__ import annotations

import argparse
import os

import pytest

from carbody_monitor.cli.args import integer, new_folder, number, output_dir, output_file


@pytest.mark.parametrize(
    ("conv", "text", "fragment"),
    [
        (number(64, 65536), "1e9", "out of range (allowed: [64, 65536])"),
        (number(0, 1000, lo_open=True), "0", "allowed: (0, 1000]"),
        (number(0, 1), "nan", "out of range"),
        (number(0, 1), "inf", "out of range"),
        (number(0, 1), "abc", "is not a number"),
        (integer(1, 8), "0", "allowed: integer [1, 8]"),
        (integer(0, 2**32 - 1), "-1", "[0, 4294967295]"),
        (integer(1, 8), "2.5", "is not an integer"),
    ],
)
def test_numbers_out_of_range_name_the_range(conv, text, fragment):
    with pytest.raises(argparse.ArgumentTypeError) as exc:
        conv(text)
    assert fragment in str(exc.value)


def test_numbers_in_range_pass():
    assert number(64, 65536)("2048") == 2048.0 and integer(1, 8)("8") == 8


def test_output_folders(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="not a folder"):
        output_dir(str(f))
    made = output_dir(str(tmp_path / "a" / "b"))
    assert made.is_dir()
    with pytest.raises(argparse.ArgumentTypeError, match="cannot be created"):
        output_dir(str(f / "below-a-file"))


def test_new_folder_must_be_new_and_creatable(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="already exists"):
        new_folder(str(tmp_path / "full"))
    p = new_folder(str(tmp_path / "new"))
    assert not p.exists()  # probed, not left behind
    if os.path.isdir("/proc") and os.geteuid() == 0:  # root: access() says yes to /proc, the probe says no
        with pytest.raises(argparse.ArgumentTypeError, match="cannot create"):
            new_folder("/proc/carbody-monitor-test")


def test_output_file(tmp_path):
    with pytest.raises(argparse.ArgumentTypeError, match="is a folder"):
        output_file(str(tmp_path))
    with pytest.raises(argparse.ArgumentTypeError, match="cannot be written"):
        output_file(str(tmp_path / "missing" / "b.json"))
    keep = tmp_path / "keep.json"
    keep.write_text("old")
    assert output_file(str(keep)) == keep and keep.read_text() == "old"  # nothing lost by the check
    assert not output_file(str(tmp_path / "new.json")).exists()
