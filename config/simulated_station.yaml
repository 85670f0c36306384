# The simulated rig as conveyor 3's six-roller station, for the demo on its scenarios:
#   .venv/bin/monitor --scenario config/scenarios/station_overlap_rotation.yaml \
#       --params-file config/simulated_station.yaml
# Each roller's gauge is tared with the belt running empty (its strain offset takes its
# forming force away); the overlap sits on the first roller and adds 5 % of the material's
# force there. The supervisor reads the six rollers as station_3.
/**/strain_sensor:
  ros__parameters:
    gauges: [station_3_roller_1, station_3_roller_2, station_3_roller_3,
             station_3_roller_4, station_3_roller_5, station_3_roller_6]
    force_gains: [1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5, 1.0e+5]   # N per unit strain
    # the empty belt's strain: 3e-5 at no force, plus each forming force / gain
    strain_offsets: [3.30e-4, 2.80e-4, 2.30e-4, 2.50e-4, 3.00e-4, 3.40e-4]
    sample_rate: 200.0                # Hz
    cutoff_frequency: 20.0            # Hz
    publish_rate: 20.0                # Hz: what a station pattern needs, and light on a PC
    hardware_id: conveyor_3
    simulated:
      forming_forces: [30.0, 25.0, 20.0, 22.0, 27.0, 31.0]   # N, each roller's
      overlap_gain: 0.05              # 1, the overlap's share of the material's force
      overlap_angle: 0.0              # rad, on the first roller
/**/supervisor:
  ros__parameters:
    gauges: [station_3_roller_1, station_3_roller_2, station_3_roller_3,
             station_3_roller_4, station_3_roller_5, station_3_roller_6]
    hardware_id: conveyor_3
    station:
      name: station_3
      gauges: [station_3_roller_1, station_3_roller_2, station_3_roller_3,
               station_3_roller_4, station_3_roller_5, station_3_roller_6]
      overlap_angle: 0.0              # rad: the overlap on the first roller
