# Parameters of the simulator node: `ros2 run carbody_monitor sim_node --ros-args --params-file config/sim.yaml`.
# scenario: "" (manual: speed_kmh and unbalance_gm), parked, constant-300, speed-run, unbalance-growth,
#           parked-before-cleaning, parked-after-cleaning, validation-initial, validation-final
/**/sim_node:
  ros__parameters:
    vehicle_config: ""          # "" = packaged config/vehicle.yaml
    scenario: ""
    scenario_duration_s: 0.0   # s, stretch the scenario's profiles to this long (0 = its own)
    car: ""
    monitored: ""
    format: block               # block | imu
    sample_rate_hz: 2048.0      # Hz
    block_size: 256             # samples per block message
    seed: 1
    track_spectrum: ""          # "" = the vehicle config's
    track_points: 4194304
    speed_kmh: 300.0            # km/h (manual mode; live)
    unbalance_gm: -1.0          # g*m of the monitored item, -1 = config's (live)
    growth_gm_per_h: 0.0        # g*m per simulated hour (live)
    rotor_hz: 0.0               # Hz, 0 = config's (live)
    harmonic2_ratio: -1.0       # -1 = config's
    noise_density: 0.0002       # m/s^2/sqrt(Hz)
    dc_offsets_ms2: [0.004, -0.003, 0.006]   # floor, center, equipment
    gravity_ms2: 9.80665
    frame_prefix: ""
    time_scale: 1.0             # != 1 publishes /clock
    speed_rate_hz: 10.0
    truth_rate_hz: 1.0
