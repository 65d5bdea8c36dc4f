rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 20000000000
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 863
  topics_with_message_count:
  - topic_metadata:
      name: /accel/floor
      type: std_msgs/msg/Float32MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0
    message_count: 160
  - topic_metadata:
      name: /accel/center
      type: std_msgs/msg/Float32MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0
    message_count: 160
  - topic_metadata:
      name: /accel/equipment
      type: std_msgs/msg/Float32MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_0599f6f85b4bfca379873a0b4375a0aca022156bd2d7021275d116ed1fa8bfe0
    message_count: 160
  - topic_metadata:
      name: /accel/stream_info
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 1
  - topic_metadata:
      name: /vehicle/speed
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 201
  - topic_metadata:
      name: /sim/truth
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 21
  - topic_metadata:
      name: /rotor/ventilator_980
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 0
          nsec: 0
        lifespan:
          sec: 0
          nsec: 0
        liveliness: automatic
        liveliness_lease_duration:
          sec: 0
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 160
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - speed-run_0.mcap
  files:
  - path: speed-run_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
    duration:
      nanoseconds: 20000000000
    message_count: 863
  custom_data:
    carbody_monitor.sample_rate_hz: '2048'
    carbody_monitor.format: block
    carbody_monitor.block_size: '256'
    carbody_monitor.scenario: speed-run
    carbody_monitor.seed: '1'
    carbody_monitor.car: ''
    carbody_monitor.train: ''
    carbody_monitor.vehicle_car: validation
    carbody_monitor.monitored: ventilator_980
    carbody_monitor.items: ventilator_980
    carbody_monitor.vehicle_digest: 07d2af2f6d8861ae
    carbody_monitor.vehicle_config: "vehicle:\n  m_c: 44000.0\n  J_c: 2700000.0\n\
      \  L: 24.275\n  f_1: 10.0\n  EI: null\n  zeta_bend: 0.02\n  n_modes: 3\n  m_b:\
      \ 2400.0\n  J_b: 2200.0\n  k1: 1400000.0\n  c1: 80000.0\n  k2: 600000.0\n  c2:\
      \ 80000.0\n  k1_series: 5000000.0\n  k2_series: 5000000.0\n  l_b: 8.6875\n \
      \ l_w: 1.25\ntrack:\n  spectrum: tbt3352\n  wavelength_min_m: 2.0\n  wavelength_max_m:\
      \ 200.0\n  extend_to_m: 0.5\n  contact_patch_m: 0.013\ncars:\n  field_test_1:\n\
      \  - name: ventilator\n    mass_kg: 300.0\n    x_m: -4.0\n    mount: elastic\n\
      \    f_mount_hz: 9.0\n    k_mount_n_per_m: null\n    xi_mount: 0.1\n    rotor_hz:\
      \ 24.5\n    rotor_rpm: null\n    unbalance_gm: 3.0\n    phase_deg: 0.0\n   \
      \ harmonic2_ratio: 0.0\n    harmonic2_phase_deg: 0.0\n    note: ventilating\
      \ device of field test 1\n  - name: transformer_fan\n    mass_kg: 450.0\n  \
      \  x_m: 1.0\n    mount: elastic\n    f_mount_hz: 8.0\n    k_mount_n_per_m: null\n\
      \    xi_mount: 0.1\n    rotor_hz: 52.4\n    rotor_rpm: null\n    unbalance_gm:\
      \ 12.0\n    phase_deg: 0.0\n    harmonic2_ratio: 0.1\n    harmonic2_phase_deg:\
      \ 0.0\n    note: cooling fan of the traction transformer\n  - name: motor_fan\n\
      \    mass_kg: 120.0\n    x_m: 6.5\n    mount: elastic\n    f_mount_hz: 12.0\n\
      \    k_mount_n_per_m: null\n    xi_mount: 0.1\n    rotor_hz: null\n    rotor_rpm:\
      \ 2910.0\n    unbalance_gm: 4.0\n    phase_deg: 0.0\n    harmonic2_ratio: 0.0\n\
      \    harmonic2_phase_deg: 0.0\n    note: cooling fan of the traction motor\n\
      \  - name: air_conditioner\n    mass_kg: 600.0\n    x_m: -7.5\n    mount: elastic\n\
      \    f_mount_hz: 10.0\n    k_mount_n_per_m: null\n    xi_mount: 0.08\n    rotor_hz:\
      \ null\n    rotor_rpm: 6000.0\n    unbalance_gm: 2.0\n    phase_deg: 0.0\n \
      \   harmonic2_ratio: 0.0\n    harmonic2_phase_deg: 0.0\n    note: air conditioner\
      \ compressor/fan\n  - name: unidentified\n    mass_kg: 200.0\n    x_m: 3.0\n\
      \    mount: elastic\n    f_mount_hz: 10.0\n    k_mount_n_per_m: null\n    xi_mount:\
      \ 0.1\n    rotor_hz: 28.71\n    rotor_rpm: null\n    unbalance_gm: 2.0\n   \
      \ phase_deg: 0.0\n    harmonic2_ratio: 0.0\n    harmonic2_phase_deg: 0.0\n \
      \   note: the unattributed 28.71 Hz floor peak of field test 1; not in the analysis\n\
      \      catalogue\n  validation:\n  - name: ventilator_980\n    mass_kg: 980.0\n\
      \    x_m: 1.0\n    mount: elastic\n    f_mount_hz: null\n    k_mount_n_per_m:\
      \ 5853000.0\n    xi_mount: 0.1\n    rotor_hz: 37.5\n    rotor_rpm: null\n  \
      \  unbalance_gm: 10.0\n    phase_deg: 0.0\n    harmonic2_ratio: 0.2\n    harmonic2_phase_deg:\
      \ 0.0\n    note: ventilating device of 980 kg, the validation case\n  in_service:\n\
      \  - name: ventilator_980\n    mass_kg: 980.0\n    x_m: 1.0\n    mount: elastic\n\
      \    f_mount_hz: null\n    k_mount_n_per_m: 5853000.0\n    xi_mount: 0.1\n \
      \   rotor_hz: 37.5\n    rotor_rpm: null\n    unbalance_gm: 4.0\n    phase_deg:\
      \ 0.0\n    harmonic2_ratio: 0.2\n    harmonic2_phase_deg: 0.0\n    note: ventilating\
      \ device of 980 kg, the validation case\n  - name: transformer_fan\n    mass_kg:\
      \ 450.0\n    x_m: -5.0\n    mount: elastic\n    f_mount_hz: 8.0\n    k_mount_n_per_m:\
      \ null\n    xi_mount: 0.1\n    rotor_hz: 52.4\n    rotor_rpm: null\n    unbalance_gm:\
      \ 3.0\n    phase_deg: 0.0\n    harmonic2_ratio: 0.0\n    harmonic2_phase_deg:\
      \ 0.0\n    note: cooling fan of the traction transformer\n  - name: motor_fan\n\
      \    mass_kg: 120.0\n    x_m: 6.5\n    mount: elastic\n    f_mount_hz: 12.0\n\
      \    k_mount_n_per_m: null\n    xi_mount: 0.1\n    rotor_hz: null\n    rotor_rpm:\
      \ 2910.0\n    unbalance_gm: 3.0\n    phase_deg: 0.0\n    harmonic2_ratio: 0.0\n\
      \    harmonic2_phase_deg: 0.0\n    note: cooling fan of the traction motor\n\
      \  - name: air_conditioner\n    mass_kg: 600.0\n    x_m: -7.5\n    mount: elastic\n\
      \    f_mount_hz: 10.0\n    k_mount_n_per_m: null\n    xi_mount: 0.08\n    rotor_hz:\
      \ null\n    rotor_rpm: 6000.0\n    unbalance_gm: 2.0\n    phase_deg: 0.0\n \
      \   harmonic2_ratio: 0.0\n    harmonic2_phase_deg: 0.0\n    note: air conditioner\
      \ compressor/fan\ncar: validation\nmonitored: ventilator_980\nstudies:\n  item:\
      \ ventilator_980\n  speeds_kmh:\n  - 200.0\n  - 250.0\n  - 300.0\n  - 350.0\n\
      \  - 400.0\n  unbalance_gm: 10.0\n  f_mount_hz: 6.0\n  xi_mount: 0.1\n  x_m:\
      \ 1.0\n  validation_k_initial_n_per_m: 5853000.0\n  validation_k_final_n_per_m:\
      \ 1951000.0\n  validation_speed_kmh: 300.0\n  validation_bands_hz:\n  - - 35.0\n\
      \    - 40.0\n  - - 70.0\n    - 80.0\ntolerances:\n  equipment_mass_rel: 0.05\n\
      \  mount_stiffness_rel: 0.1\n  mount_damping_rel: 0.3\n  position_m: 0.1\n \
      \ first_bending_rel: 0.05\n  sensor_gain_rel: 0.03\n"
    carbody_monitor.sample_rate_source: stream_info
    carbody_monitor.chunk_compression: zstd
  ros_distro: jazzy
