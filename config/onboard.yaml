# One parameter file for a car in service (launch/onboard.launch.py): the monitor on the car's real
# accelerometers and the recorder in event mode. "/**" applies to every node, "/**/<node>" to that node in
# any namespace (a car is a namespace: namespace:=car05). Values not given here keep the nodes' defaults
# (config/analysis.yaml and config/recorder.yaml list every parameter; test/nodes/test_param_files.py checks
# this file against the declarations).
/**:
  ros__parameters:
    vehicle_config: ""          # the car's vehicle YAML ("" = packaged config/vehicle.yaml)
    car: in_service             # which car of the vehicle config this is
    monitored: ventilator_980   # the item carrying the equipment accelerometer
/**/analysis_node:
  ros__parameters:
    format: imu                 # per-sample sensor_msgs/Imu from the drivers (block: Float32MultiArray)
    sample_rate_hz: 2048.0      # Hz, the drivers' rate when they publish no accel/stream_info
    channels: [floor, center, equipment]
    calibration_file: ""        # from `carbody-monitor calibrate` at commissioning
/**/recorder_node:
  ros__parameters:
    mode: event                 # continuous | event
    archive: /var/lib/carbody_monitor/archive   # the car's archive folder
    topics: [accel/floor, accel/center, accel/equipment, accel/stream_info, vehicle/speed, /diagnostics, "rotor/*"]
    compression: zstd
    pre_trigger_s: 60.0         # s kept before a change of the monitor's states
    post_trigger_s: 60.0        # s kept after it
    snapshot_period_s: 86400.0  # s, one routine snapshot a day
    snapshot_duration_s: 120.0  # s
    snapshot_speed_kmh: [250.0, 320.0]   # km/h, the band a routine snapshot is taken in
    quota_mb: 20000.0           # MB, the archive's disk quota (alarm bags are deleted last)
    trigger: analysis_node      # /diagnostics statuses whose name contains this trigger an event
    car_id: ""                  # "" = the namespace
    train_id: ""                # the train this car belongs to
    operating_hours: 0.0        # h at the first start (the archive keeps counting)
    flush_period_s: 1.0
