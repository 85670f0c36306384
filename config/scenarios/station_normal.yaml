# Ten minutes of the six-roller station running normally (the rig's simulated.forming_forces
# set) on four feeds, 150 s each: a recording to learn the rollers' band from
# (`make station-band` writes config/simulated_station_band.yaml from it).
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# 30 mm coal at 2 m/s (the model's belt_speed): 180 to 396 t/h, fill ratio 0.42 to 0.93.
duration: 600.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 50.0}
  - {time: 150.0, particle_size: 0.03, mass_flow: 83.3}
  - {time: 300.0, particle_size: 0.03, mass_flow: 110.0}
  - {time: 450.0, particle_size: 0.03, mass_flow: 66.7}
events: []
