"""The main job end to end (``carbody-monitor demo``): launcher, watcher, report.

The demo starts the nodes ``launch/demo.launch.py`` starts, as processes, watches their topics
and reports against the simulator's truth. It reads the monitored item, the speed and the
alarm levels from its scenario and the analysis configuration.
"""
