# Example: the feed of conveyor 3 from its PLC, beside strain_sensor_six_gauges.yaml. The
# belt scale's rate is in holding register 100 in 0.1 t/h, the drive's belt speed in 101 in
# 0.01 m/s; the particle size is the primary crusher's closed-side setting, fixed here
# (change it with the crusher). Replace the host and the register map with the plant's.
/**/plant_feed:
  ros__parameters:
    period: 0.2                       # s
    particle_size:
      source: parameter
      value: 0.05                     # m: crusher closed-side setting
    mass_flow:
      source: modbus
      address: 100
      scale: 0.1
      unit: t/h
    belt_speed:
      source: modbus
      address: 101
      scale: 0.01
      unit: m/s
    modbus:
      host: 127.0.0.1                 # the PLC's address on the plant network
      port: 502
      unit_id: 1
      register_type: holding          # read holding registers (function code 3)
      data_type: uint16
    hardware_id: conveyor_3
