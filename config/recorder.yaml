# Parameters of the recorder node: `--ros-args --params-file config/recorder.yaml`.
# "/**/recorder_node" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).
/**/recorder_node:
  ros__parameters:
    output: ""                  # bag folder to create ("" = rec_<node time>)
    topics: [accel/floor, accel/center, accel/equipment, accel/stream_info, vehicle/speed, /diagnostics, sim/truth, rotor/*]
    compression: zstd           # none | zstd
    split_size_mb: 0.0          # MB, 0 = never split
    split_duration_s: 0.0       # s, 0 = never split
    flush_period_s: 1.0         # s, chunks are closed and flushed at least this often
    sample_rate_hz: 2048.0      # Hz, only for streams without accel/stream_info
    vehicle_config: ""          # "" = packaged config/vehicle.yaml
    discovery_period_s: 1.0
