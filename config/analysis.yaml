# Parameters of the analysis node (also read by `carbody-monitor analyze`): `--ros-args --params-file config/analysis.yaml`.
# "/**/analysis_node" matches the node in any namespace (a car is a namespace: -r __ns:=/car05).
# Made from the parameter declarations (carbody_monitor.nodes.param_files, `make params`): edit those.
/**/analysis_node:
  ros__parameters:
    vehicle_config: ""                  # vehicle YAML ('' = the stream's, else packaged config/vehicle.yaml)
    car: ""                             # car of the vehicle config ('' = the stream's, else the config's)
    monitored: ""                       # item carrying the equipment sensor ('' = the stream's, else the config's)
    sample_rate_hz: 2048.0              # accelerometer sample rate when the stream publishes no accel/stream_info [Hz] (allowed: > 0 and <= 100000)
    autostart: true                     # configure and activate at start (false: wait for lifecycle transitions)
    format: block                       # accelerometer message format (allowed: one of block, imu)
    imu_decode: raw                     # imu format: raw CDR decoded in numpy batches (raw), or one rclpy message each (typed, the old path) (allowed: one of raw, typed)
    executor: batched                   # node: rclpy's SingleThreadedExecutor with the accel topics' queues taken every 0.2 s (batched: no callback per message), one callback per message (single), or, imu format, rclpy's EventsExecutor (allowed: one of batched, events, single)
    # accel/<channel> (allowed: one of floor, center, equipment)
    channels: [floor, center, equipment]
    topics: []                          # ROLE=TOPIC[:AXIS] per channel, e.g. floor=/imu_floor/data:z (empty: the .../accel/<channel> topics)
    speed_topic: ""                     # speed topic: std_msgs/Float64, geometry_msgs/TwistStamped or nav_msgs/Odometry ('' = vehicle/speed)
    machine_config: ""                  # machine YAML: items monitored without a car model, instead of the vehicle ('' = the car)
    stream_info_timeout_s: 2.0          # hold data this long for accel/stream_info before using sample_rate_hz [s] (allowed: >= 0 and <= 60)
    expected_block_size: 0              # samples per block message (0: any) (allowed: >= 0 and <= 1048576)
    resolution_hz: 0.25                 # Welch frequency resolution: segments of rate/resolution samples (4 s at 0.25 Hz), at any rate [Hz] (allowed: > 0 and <= 100)
    overlap: 0.5                        # Welch segment overlap (fraction of a segment) (allowed: >= 0 and < 1)
    n_averages: 8                       # segments averaged (allowed: >= 1 and <= 1000)
    window: hann                        # Welch window (allowed: one of hann, hamming, blackman, flattop, boxcar)
    f_min_hz: 5.0                       # lower edge of the peak search [Hz] (allowed: >= 0)
    f_max_hz: 200.0                     # upper edge of the peak search (at most 0.45 x the analysis rate is used) [Hz] (allowed: > 0)
    max_analysis_rate_hz: 4096.0        # a channel sampled faster is decimated (anti-alias FIR) to at most this rate for the PSD [Hz] (allowed: >= 100 and <= 100000)
    rate_fit_s: 10.0                    # stamped samples: the rate is fitted to stamp vs count over windows this long [s] (allowed: > 0 and <= 3600)
    rate_tolerance: 0.005               # stamps' rate off the stream's rate by more than this: rate_mismatch (allowed: > 0 and <= 0.5)
    topic_rate_tolerance: 0.1           # accel/<channel> frequency status: messages per second off the expected by more than this (WARN; diagnostic_updater's FrequencyStatus default: arrivals jitter with the transport) (allowed: > 0 and <= 1)
    max_fill_s: 0.05                    # stamped samples: a dropout up to this long is filled by interpolation [s] (allowed: >= 0 and <= 10)
    prominence_db: 10.0                 # peak prominence over the local floor [dB] (allowed: > 0 and <= 100), live
    wlen_hz: 8.0                        # neighbourhood for prominence and floor [Hz] (allowed: > 0 and <= 100)
    max_peaks: 12                       # peaks reported per channel (allowed: >= 1 and <= 100)
    analysis_interval_s: 8.0            # data time between analyses of the averaged PSD (0 = every segment) [s] (allowed: >= 0 and <= 3600)
    baseline_s: 120.0                   # data seconds to learn the baseline [s] (allowed: >= 0 and <= 1e+06)
    growth_ratio: 1.15                  # amplitude growth the detector is tuned to (allowed: > 1 and <= 10), live
    sigma_floor: 0.03                   # floor of the baseline scatter of ln(A) (allowed: > 0 and <= 1)
    cusum_h: 5.0                        # CUSUM alarm threshold (allowed: > 0 and <= 1000), live
    min_duration_s: 5.0                 # time a condition must hold to change state [s] (allowed: >= 0 and <= 3600), live
    limit_gm: 4.0                       # unbalance limit (new equipment: 4 g*m) [g*m] (allowed: > 0 and <= 1000), live
    error_margin: 0.2                   # ERROR above limit*(1+margin) (allowed: >= 0 and <= 10), live
    error_confidence: 0.95              # ERROR only when the lower bound at this confidence is above (allowed: >= 0.5 and < 1), live
    warn_confidence: 0.84               # WARN when the lower bound at this confidence is above (allowed: >= 0.5 and < 1), live
    false_detection: 0.0001             # probability of calling noise a rotor line (per search window) (allowed: > 0 and <= 0.1), live
    drift_fraction: 0.03                # rotor frequency drift searched around the nominal (fraction) (allowed: >= 0 and <= 0.2)
    calibration_file: ""                # influence coefficients from `carbody-monitor calibrate` ('' = model)
    mount_averages: 64                  # floor/equipment Welch segment pairs averaged for the mount transmissibility (allowed: >= 4 and <= 10000)
    mount_baseline_s: 300.0             # data seconds to learn the mount frequency [s] (allowed: >= 0 and <= 1e+06)
    mount_change: 0.05                  # mount frequency change from its baseline that is a WARN (fraction) (allowed: > 0 and <= 1), live
    mount_broken: 0.3                   # mount frequency change from its baseline that is an ERROR (allowed: > 0 and <= 1), live
    bearing_window_s: 5.0               # bearing envelope analysis: window length (full-rate samples) [s] (allowed: > 0.5 and <= 120)
    bearing_averages: 8                 # bearing envelope spectra averaged (windows) (allowed: >= 1 and <= 1000)
    bearing_slip: 0.015                 # bearing defect frequency searched within this fraction (slip) (allowed: > 0 and <= 0.1)
    bearing_error_ratio: 4.0            # defect line grown this much over its level when first named: ERROR (allowed: > 1 and <= 1000), live
    speed_bin_kmh: 25.0                 # speed bin of the floor baseline [km/h] (allowed: > 0 and <= 500)
    flat_threshold: 1.0e-06             # peak-to-peak range below which a block is flat (dead sensor) [m/s^2] (allowed: >= 0)
    stale_timeout_s: 3.0                # no data for this long: STALE [s] (allowed: > 0 and <= 3600)
    speed_timeout_s: 5.0                # no speed for this long: STALE [s] (allowed: > 0 and <= 3600)
    problem_hold_s: 10.0                # a problem keeps WARN this long [s] (allowed: > 0 and <= 3600)
    machine_class: I                    # ISO 10816-1 class of the equipment (allowed: one of I, II, III, IV)
    catalogue: ""                       # catalogue YAML ('' = packaged config/catalogue.yaml)
    baseline_file: ""                   # JSON baseline to load instead of learning ('' = learn)
    report_period_s: 1.0                # diagnostics period [s] (allowed: > 0 and <= 3600)
    publish_psd: true                   # publish psd/<channel>, live
    foxglove_port: 0                    # Foxglove live view: WebSocket port on 127.0.0.1 (0 = off; foxglove extra) (allowed: >= 0 and <= 65535)
