# Rotating equipment the monitor attributes peaks to (field-tests.md, both cars).
# An item whose name equals an item of the vehicle config gets an unbalance estimate.
order_tolerance_hz: 0.5
items:
  - name: ventilator
    nominal_hz: 24.5
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: ventilating device (field test 1)
  - name: transformer_fan
    nominal_hz: 52.4
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: cooling fan of the traction transformer (field test 1, the unbalanced rotor)
  - name: motor_fan
    nominal_rpm: 2910
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: cooling fan of the traction motor (field test 1, floor 48.99 Hz)
  - name: air_conditioner
    nominal_rpm: 6000
    tolerance_hz: 1.5
    harmonics: [1]
    description: air conditioner (field test 1, floor 99.96 Hz)
  - name: ventilator_980
    nominal_hz: 37.5
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: ventilating device of 980 kg (field test 2, validation case)
