# strain_sensor: one gauge on the simulated rig, every parameter written out at its default
# (a test holds this file to the declared table). SI units; bridge readings are Vout / Vex
# (V/V). Units and ranges: `ros2 param describe /strain_sensor <name>`, or the README.
/**/strain_sensor:
  ros__parameters:
    source: simulated                 # simulated | modbus | tdms
    gauges: [gauge_0]                 # frame ids, in channel order
    force_gains: [1.0e+5]             # N per unit strain: the PLANT CALIBRATION (placeholder)
    strain_offsets: [0.0]             # set by ~/tare with the belt running empty
    gauge_factor: 2.0
    gauge_resistance: 120.0           # ohm
    lead_resistance: 0.0              # ohm
    excitation: 5.0                   # V
    sample_rate: 1000.0               # Hz
    cutoff_frequency: 20.0            # Hz, as the study
    filter_order: 4
    publish_rate: 100.0               # Hz
    full_scale: 2.0e-3                # V/V (2 mV/V converter range)
    gap_timeout: 0.1                  # s
    read_period: 0.01                 # s
    tare_window: 2.0                  # s
    tare_max_deviation: 5.0e-6        # strain
    state_directory: state            # the kept tare: state/tare_<namespace>_strain_sensor.yaml
    stale_timeout: 1.0                # s
    max_dropped_fraction: 0.01
    diagnostic_period: 1.0            # s
    hardware_id: pipe_conveyor
    simulated:
      scenario: ""                    # e.g. config/scenarios/oversize_lumps.yaml
      plant_bias: 1.08
      zero_offset: 3.0e-5
      belt_speed: 2.0                 # m/s, until belt/speed arrives
      seed: 0
      forming_forces: []              # N per roller: the gauges as a station (empty: none)
      overlap_gain: 0.2               # 1, a station's overlap: its share of the material
      overlap_angle: 0.0              # rad, a station's overlap when the belt runs right
    modbus:                           # read only with source: modbus
      host: 127.0.0.1
      port: 502
      unit_id: 1
      register_type: input            # input (function code 4) | holding (3); never writes
      addresses: [0]                  # first register of each gauge channel
      data_type: int16                # int16 | uint16 | int32 | float32
      scales: [0.001]                 # modbus.unit per count, per channel
      unit: mV/V                      # V | mV/V
      timeout: 0.5                    # s
      max_backoff: 5.0                # s
    tdms:                             # read only with source: tdms
      path: ""
      group: bridge
      channels: [""]                  # [""]: every channel of the group
      unit: mV/V                      # V | mV/V
      scale: 1.0
      realtime: true
