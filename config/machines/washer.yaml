# A washing machine's drum through its spin cycle: no tachometer, the 1x is tracked from the spectrum.
machine: washer
description: front-loading washing machine, accelerometer on the cabinet
items:
  drum:
    sensor: equipment
    search_hz: [4.0, 25.0]   # run-up from ~5 Hz to ~19 Hz (1150 r/min)
    slew_hz_per_s: 1.0
    harmonics: [1, 2, 3]
