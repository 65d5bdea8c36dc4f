"""rosbag2 (MCAP) bags: reading, writing, recovery, information, datasets and offline analysis.

Built on the ``mcap`` library (records, chunks, indexes) and ``rosbags`` (CDR and message
definitions, Jazzy type store). Never imports rclpy.
"""
