# Parameters of the simulator node: `--ros-args --params-file config/sim.yaml`.
# "/**/sim_node" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).
# Made from the parameter declarations (carbody_monitor.nodes.param_files, `make params`): edit those.
/**/sim_node:
  ros__parameters:
    car_id: ""                          # the car's identity in the stream and its bags ('' = the node's namespace)
    train_id: ""                        # the train's identity in the stream and its bags
    vehicle_config: ""                  # vehicle YAML ('' = packaged config/vehicle.yaml)
    scenario: ""                        # named preset ('' = manual speed and unbalance) (allowed: one of "", parked-before-cleaning, parked-after-cleaning, validation-initial, validation-final, constant-300, unbalance-growth, demo-growth, speed-run, parked, bearing-defect-growth)
    scenario_duration_s: 0.0            # stretch the scenario to this long (0 = its own) [s] (allowed: >= 0 and <= 1e+07)
    car: ""                             # car of the vehicle config ('' = the scenario's or the config's)
    monitored: ""                       # item carrying the equipment sensor ('' = the scenario's or the config's)
    format: block                       # accelerometer message format (allowed: one of block, imu)
    sample_rate_hz: 2048.0              # accelerometer sample rate [Hz] (allowed: >= 64 and <= 25000)
    block_size: 2048                    # samples per block message (allowed: >= 1 and <= 65536)
    seed: 1                             # seed of track and sensor noise (allowed: >= 0 and <= 2147483647)
    track_spectrum: ""                  # track spectrum ('' = the vehicle config's) (allowed: one of "", tbt3352, german_low, german_high)
    track_points: 4194304               # points of the periodic track realisation (allowed: >= 4096 and <= 33554432)
    speed_kmh: 300.0                    # train speed (manual mode) [km/h] (allowed: >= 0 and <= 500), live
    unbalance_gm: -1.0                  # monitored item's unbalance (-1 = config's) [g*m] (allowed: >= -1 and <= 1000), live
    growth_gm_per_h: 0.0                # unbalance growth per simulated hour [g*m/h] (allowed: >= -1000 and <= 1000), live
    rotor_hz: 0.0                       # monitored rotor frequency (0 = config's) [Hz] (allowed: >= 0 and <= 1000), live
    harmonic2_ratio: -1.0               # 2x force / 1x force (-1 = config's) (allowed: >= -1 and <= 10)
    noise_density: 0.0002               # accelerometer noise density [m/s^2/sqrt(Hz)] (allowed: >= 0 and <= 1)
    # DC offset of floor, center, equipment [m/s^2] (allowed: >= -1 and <= 1)
    dc_offsets_ms2: [0.004, -0.003, 0.006]
    gravity_ms2: 9.80665                # gravity added to imu z (as real sensors read) [m/s^2] (allowed: >= 0 and <= 20)
    frame_prefix: ""                    # prefix of the sensor frame ids (e.g. car05/)
    bearing_defect: ""                  # a defect of the monitored item's bearing ('' = the scenario's or none) (allowed: one of "", outer_race, inner_race, rolling_element, cage)
    bearing_amplitude_ms2: 0.0          # bearing defect: peak of each impact's response (manual mode) [m/s^2] (allowed: >= 0 and <= 1000), live
    bearing_resonance_hz: 3000.0        # housing resonance the impacts ring (at most 0.4 x the sample rate used) [Hz] (allowed: > 0 and <= 12000)
    wait_for_subscribers: 0             # start the stream once this many subscribers matched every accelerometer topic (0 = now) (allowed: >= 0 and <= 100)
    stop_after_s: 0.0                   # stop publishing after this much simulated time (0 = run until stopped) [s] (allowed: >= 0 and <= 1e+07)
    time_scale: 1.0                     # simulated seconds per wall second (!= 1: publish /clock) (allowed: > 0 and <= 1000)
    speed_rate_hz: 10.0                 # vehicle/speed rate [Hz] (allowed: > 0 and <= 1000)
    truth_rate_hz: 1.0                  # sim/truth rate [Hz] (allowed: > 0 and <= 100)
