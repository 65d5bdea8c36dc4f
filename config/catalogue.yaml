# Rotating equipment the monitor attributes peaks to. Each name is an item of the vehicle
# configuration (config/vehicle.yaml), where its rotor frequency, mass and mount are defined;
# items not fitted to the monitored car are skipped. A name the vehicle config lacks is an error.
order_tolerance_hz: 0.5
items:
  - name: ventilator
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: ventilating device (field test 1)
  - name: transformer_fan
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: cooling fan of the traction transformer (field test 1, the unbalanced rotor)
  - name: motor_fan
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: cooling fan of the traction motor (field test 1, floor 48.99 Hz)
  - name: air_conditioner
    tolerance_hz: 1.5
    harmonics: [1]
    description: air conditioner (field test 1, floor 99.96 Hz)
  - name: ventilator_980
    tolerance_hz: 1.0
    harmonics: [1, 2]
    description: ventilating device of 980 kg (field test 2, validation case)
