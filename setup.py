"""ament_python package carbody_monitor (``ros2 run``-compatible, also pip-installable)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "carbody_monitor"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*", "sim_node", "sim_node.*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
    ],
    python_requires=">=3.11",
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "pyyaml>=6.0",
        "rosbags>=0.11.9",
        "mcap>=1.6",
    ],
    extras_require={
        # On a real ROS 2 install, colcon and the system rclpy are used instead of these.
        "ros": ["ros-jazzy-rclpy[fastrtps]>=7.1.6", "ros-jazzy-common-interfaces>=5.3.6"],
        "plot": ["matplotlib>=3.6"],  # Noble ships python3-matplotlib 3.6.3 (the Noble lane runs it)
        # The depot's fleet analysis (`carbody-monitor fleet`): Dask's distributed scheduler, Parquet, DuckDB.
        "fleet": ["dask[distributed]>=2024.8", "pyarrow>=16", "duckdb>=1.1"],
        # The live view in Foxglove (`demo --foxglove`, analysis_node's foxglove_port).
        "foxglove": ["foxglove-sdk>=0.30"],
        "test": ["pytest>=9.0", "mypy>=2.4", "ruff>=0.17", "mcap-ros2-support>=0.6", "types-PyYAML", "websockets>=13"],
    },
    zip_safe=True,
    maintainer="carbody_monitor developers",
    maintainer_email="dev@carbody-monitor.invalid",
    description="Car-body vibration monitoring of underframe rotating equipment (ROS 2 Jazzy)",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "carbody-monitor = carbody_monitor.cli:main",
            "sim_node = sim_node.node:main",
            "analysis_node = carbody_monitor.nodes.analysis_node:main",
            "recorder_node = carbody_monitor.nodes.recorder_node:main",
            "player_node = carbody_monitor.nodes.player_node:main",
            "onboard_set = carbody_monitor.nodes.onboard_set:main",
        ],
    },
)
