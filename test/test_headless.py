"""The numerical core imports without ROS: importing it must not import rclpy."""

import subprocess
import sys


def test_core_does_not_import_rclpy():
    code = (
        "import sys\n"
        "import carbody_monitor.model.studies, carbody_monitor.model.synthesis, carbody_monitor.cli\n"
        "import carbody_monitor.analysis, carbody_monitor.bag\n"
        "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rosidl'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
