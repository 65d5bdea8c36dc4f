"""The simulator node: a thin rclpy adapter over :mod:`carbody_monitor.model`."""
