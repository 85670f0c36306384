# Example: a six-gauge station (one gauge per roller of a hexagonal idler station) read from
# a bridge transmitter over Modbus TCP. Replace the host, the register map and the
# calibration with the plant's; tare each gauge with the belt running empty
# (`ros2 service call /strain_sensor/tare std_srvs/srv/Trigger`).
/**/strain_sensor:
  ros__parameters:
    source: modbus
    gauges: [station_3_roller_1, station_3_roller_2, station_3_roller_3,
             station_3_roller_4, station_3_roller_5, station_3_roller_6]
    force_gains: [1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5]   # N per unit strain
    strain_offsets: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    sample_rate: 200.0                # Hz: the poll rate
    cutoff_frequency: 20.0            # Hz, below the 100 Hz Nyquist frequency
    publish_rate: 100.0               # Hz, divides the poll rate
    full_scale: 2.0e-3                # V/V
    hardware_id: conveyor_3
    modbus:
      host: 127.0.0.1                 # the transmitter's address on the plant network
      port: 502
      unit_id: 1
      register_type: input            # read input registers (function code 4); never writes
      addresses: [0, 2, 4, 6, 8, 10]  # one float32 (two registers) per gauge
      data_type: float32
      scales: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      unit: mV/V
      timeout: 0.5                    # s
      max_backoff: 5.0                # s
