# strain_sensor: one gauge on the simulated rig (the defaults, written out). SI units;
# bridge readings are Vout / Vex (V/V). Every parameter, its unit and range:
# `ros2 param describe /strain_sensor <name>` or pipe_conveyor_monitor/nodes/strain_sensor_parameters.py.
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
    tare_window: 2.0                  # s
    tare_max_deviation: 5.0e-6        # strain
    stale_timeout: 1.0                # s
    max_dropped_fraction: 0.01
    hardware_id: pipe_conveyor_study_rig
    simulated:
      scenario: ""                    # e.g. config/scenarios/oversize_lumps.yaml
      plant_bias: 1.08
      zero_offset: 3.0e-5
