# The Case Western Reserve University bearing rig (2 hp motor, drive-end accelerometer), as a machine file.
# Analyse its 10 s records at 1 Hz resolution: analyze BAG --machine config/machines/cwru_rig.yaml
#   --param resolution_hz=1.0
machine: cwru_rig
description: CWRU bearing data centre motor test rig, 0 hp load
items:
  motor:
    sensor: equipment
    rotor_rpm: 1797          # nominal at 0 hp (slip varies with load: 1772, 1750, 1730 r/min at 1-3 hp)
    harmonics: [1, 2, 3, 4]
    description: induction motor shaft, drive-end bearing SKF 6205-2RS JEM
    bearing:                 # SKF 6205-2RS JEM deep-groove ball bearing (drive end)
      elements: 9
      element_diameter_m: 0.0079400   # 0.3126 in
      pitch_diameter_m: 0.0390398     # 1.537 in
      contact_angle_deg: 0.0
