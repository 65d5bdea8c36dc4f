# Parameters of the recorder node: `--ros-args --params-file config/recorder.yaml`.
# "/**/recorder_node" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).
# Made from the parameter declarations (carbody_monitor.nodes.param_files, `make params`): edit those.
/**/recorder_node:
  ros__parameters:
    car_id: ""                          # the car's identity in the stream and its bags ('' = the node's namespace)
    train_id: ""                        # the train's identity in the stream and its bags
    vehicle_config: ""                  # vehicle YAML ('' = the stream's, else packaged config/vehicle.yaml)
    car: ""                             # car of the vehicle config ('' = the stream's, else the config's)
    monitored: ""                       # item carrying the equipment sensor ('' = the stream's, else the config's)
    sample_rate_hz: 2048.0              # accelerometer sample rate when the stream publishes no accel/stream_info [Hz] (allowed: > 0 and <= 100000)
    pre_trigger_s: 60.0                 # kept before a state change [s] (allowed: >= 0 and <= 3600)
    post_trigger_s: 60.0                # kept after a state change [s] (allowed: >= 0 and <= 3600)
    snapshot_period_s: 86400.0          # routine snapshot period (0 = none) [s] (allowed: >= 0 and <= 1e+07)
    snapshot_duration_s: 120.0          # routine snapshot length [s] (allowed: > 0 and <= 3600)
    snapshot_speed_kmh: [250.0, 320.0]  # speed band a snapshot is taken in [km/h] (allowed: >= 0 and <= 600)
    quota_mb: 2000.0                    # disk quota of the archive [MB] (allowed: > 0.5 and <= 1e+07)
    trigger: analysis_node              # a /diagnostics status whose name contains this triggers
    compression: none                   # MCAP chunk compression (zstd: opt-in) (allowed: one of none, zstd)
    flush_period_s: 1.0                 # close and flush chunks at least this often [s] (allowed: > 0 and <= 60)
    autostart: true                     # configure and activate at start (false: wait for lifecycle transitions)
    output: ""                          # bag folder to create ('' = rec_<node time>)
    # topics to record (relative: in the namespace)
    topics: [accel/floor, accel/center, accel/equipment, accel/stream_info, vehicle/speed, /diagnostics, sim/truth, "rotor/*"]
    split_size_mb: 0.0                  # start a new file above this size (0 = never) [MB] (allowed: >= 0 and <= 1e+06)
    split_duration_s: 0.0               # start a new file after this long (0 = never) [s] (allowed: >= 0 and <= 1e+07)
    discovery_period_s: 1.0             # how often to look for new publishers [s] (allowed: > 0 and <= 60)
    mode: continuous                    # record everything, or events on a car (allowed: one of continuous, event)
    archive: archive                    # event mode: the archive folder of the car's bags
    operating_hours: 0.0                # operating hours at start (event mode continues the archive's count) [h] (allowed: >= 0 and <= 1e+06)
    executor: batched                   # rclpy's SingleThreadedExecutor with every topic's queue taken every 0.2 s (batched: no callback per message; with use_sim_time one per message, for the ROS time at arrival), one callback per message (single), or its EventsExecutor (C++ dispatch: no publication sequence numbers, the QoS kept as first matched) (allowed: one of batched, events, single)
