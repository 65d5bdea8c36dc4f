"""Where the tests find the repository's files: the project root (the folder of setup.py) and what is in it."""

from pathlib import Path

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "setup.py").is_file())
TEST = ROOT / "test"
DATA = TEST / "data"
ROSBAG2_BAGS = DATA / "rosbag2-test-bags"  # vendored from rosbag2's own test resources, Apache-2.0
PREVIOUS_FORMAT = DATA / "previous-format"
SHIPPED = ROOT / "bags"
CONFIG = ROOT / "config"
