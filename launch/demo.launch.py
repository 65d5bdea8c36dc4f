"""The demo of ``carbody-monitor demo`` as a launch file: a growing unbalance at 20x real time.

    ros2 launch carbody_monitor demo.launch.py
    ros2 topic echo /diagnostics     # watch the ventilator go OK -> WARN -> ERROR

The simulator publishes /clock (time_scale != 1); the monitor and the recorder follow it.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "carbody_monitor"


def generate_launch_description() -> LaunchDescription:
    time_scale = LaunchConfiguration("time_scale")
    return LaunchDescription(
        [
            DeclareLaunchArgument("time_scale", default_value="20.0", description="simulated s per wall s"),
            DeclareLaunchArgument("output", default_value="demo_bag", description="bag folder"),
            Node(
                package=PACKAGE,
                executable="analysis_node",
                name="analysis_node",
                parameters=[
                    {"use_sim_time": True, "car": "in_service", "monitored": "ventilator_980", "baseline_s": 120.0}
                ],
            ),
            Node(
                package=PACKAGE,
                executable="recorder_node",
                name="recorder_node",
                parameters=[{"use_sim_time": True, "output": LaunchConfiguration("output"), "compression": "zstd"}],
            ),
            Node(
                package=PACKAGE,
                executable="sim_node",
                name="sim_node",
                parameters=[
                    {
                        "scenario": "demo-growth",
                        "time_scale": time_scale,
                        "block_size": 1024,
                        "track_points": 1048576,
                        "wait_for_subscribers": 2,
                    }
                ],
            ),
        ]
    )
