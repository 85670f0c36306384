# Example: the supervisor of conveyor 3's six-gauge station (strain_sensor_six_gauges.yaml,
# feed from plant_feed_station_3.yaml), serving its alarm registers to the PLC
# (msg_schemas/alarm_registers.yaml: gauge slot k is the k-th gauge below). Replace the
# address with this PC's address on the control network; everything else is the default.
/**/supervisor:
  ros__parameters:
    gauges: [station_3_roller_1, station_3_roller_2, station_3_roller_3,
             station_3_roller_4, station_3_roller_5, station_3_roller_6]
    hardware_id: conveyor_3
    alarm_server:
      enabled: true
      address: 127.0.0.1              # this PC's address on the control network
      port: 5020                      # the PLC polls registers 0-127 (header, six gauges)
      unit_id: 1
    # the station's nodes, each a process of its own: one silent on /diagnostics is STALE
    suite_nodes: [strain_sensor, plant_feed, lateral_force_model]
