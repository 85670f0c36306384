# Ten minutes of the six-roller station running normally (the rig's simulated.forming_forces
# set) on four feeds, 150 s each: a recording to learn the rollers' band from
# (`make station-band` writes config/simulated_station_band.yaml from it).
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# 30 mm coal at 2 m/s (the model's belt_speed): 162 to 310 t/h, fill ratio 0.38 to 0.73,
# under the supervisor's fill_ratio_limit (0.75: an overfeed is an incident, and a window
# with an incident open teaches no band).
duration: 600.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 45.0}
  - {time: 150.0, particle_size: 0.03, mass_flow: 75.0}
  - {time: 300.0, particle_size: 0.03, mass_flow: 86.0}
  - {time: 450.0, particle_size: 0.03, mass_flow: 60.0}
events: []
