# plant_feed parameters, every one at its default: nothing is published until a quantity's
# source is set (parameter: a fixed value; modbus: a PLC register, read-only). SI units on
# the topics; a register may be in the unit named by <quantity>.unit.
/**/plant_feed:
  ros__parameters:
    period: 0.1                       # s: fixed values and PLC polls
    particle_size:
      source: none                    # parameter | modbus | none
      value: 0.0                      # m (source parameter)
      address: 0                      # register (source modbus)
      scale: 1.0                      # unit per raw count
      unit: m                         # m | mm
    mass_flow:
      source: none
      value: 0.0                      # kg/s
      address: 0
      scale: 1.0
      unit: kg/s                      # kg/s | t/h
    belt_speed:
      source: none
      value: 0.0                      # m/s
      address: 0
      scale: 1.0
      unit: m/s                       # m/s | m/min
    modbus:
      host: 127.0.0.1
      port: 502
      unit_id: 1
      register_type: input            # input: code 4, holding: code 3; never writes
      data_type: int16
      timeout: 0.5                    # s
      max_backoff: 5.0                # s
    diagnostic_period: 1.0            # s
    hardware_id: pipe_conveyor
