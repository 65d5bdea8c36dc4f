"""A car in service: the monitor and the recorder in event mode on the car's real accelerometers.

    ros2 launch carbody_monitor onboard.launch.py namespace:=car05 params_file:=/etc/carbody/car05.yaml

No simulator: the accelerometer drivers publish ``accel/<channel>`` (``sensor_msgs/Imu`` per sample,
or Float32MultiArray blocks with ``accel/stream_info``) and the train's speed on ``vehicle/speed`` in the
car's namespace. Both nodes read their sections of one parameter file (``/**/analysis_node`` and
``/**/recorder_node``, default the packaged ``config/onboard.yaml``): the recorder keeps the minute
around each change of the monitor's states and a routine snapshot a day, under the disk quota.

Both are lifecycle nodes that configure and activate themselves (``autostart``, the default): a node
respawned after a crash comes back active without a launch event; ``ros2 lifecycle set`` still manages them.

By default both run in one process (``onboard_set``): one DDS participant, each accelerometer message received
and taken once for both, about half the CPU of two processes at 3 × 2048 Hz per-sample Imu; a crash of either
restarts both. ``one_process:=false`` starts them as two processes, each respawned on its own.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "carbody_monitor"


def generate_launch_description() -> LaunchDescription:
    namespace = LaunchConfiguration("namespace")
    params_file = LaunchConfiguration("params_file")
    one_process = LaunchConfiguration("one_process")
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), "config"])
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="car01", description="the car's namespace"),
            DeclareLaunchArgument(
                "params_file",
                default_value=PathJoinSubstitution([config, "onboard.yaml"]),
                description="one ROS 2 parameter file for both nodes (/**/analysis_node, /**/recorder_node)",
            ),
            DeclareLaunchArgument(
                "one_process", default_value="true",
                description="both nodes in one process (onboard_set: the accelerometer topics taken once for both)",
            ),
            Node(  # no name: a name would rename both nodes of the process (__node:=); each keeps its own
                package=PACKAGE,
                executable="onboard_set",
                namespace=namespace,
                parameters=[params_file, {"use_sim_time": False, "mode": "event"}],  # mode: the recorder's
                respawn=True,  # after a crash the archive's interrupted bag is rebuilt at start
                respawn_delay=2.0,
                condition=IfCondition(one_process),
            ),
            LifecycleNode(
                package=PACKAGE,
                executable="analysis_node",
                name="analysis_node",
                namespace=namespace,
                parameters=[params_file, {"use_sim_time": False}],
                respawn=True,
                respawn_delay=2.0,
                condition=UnlessCondition(one_process),
            ),
            LifecycleNode(
                package=PACKAGE,
                executable="recorder_node",
                name="recorder_node",
                namespace=namespace,
                parameters=[params_file, {"use_sim_time": False, "mode": "event"}],
                respawn=True,  # after a crash the archive's interrupted bag is rebuilt at start
                respawn_delay=2.0,
                condition=UnlessCondition(one_process),
            ),
        ]
    )
