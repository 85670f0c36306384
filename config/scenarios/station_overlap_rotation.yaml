# A six-roller station (the rig's simulated.forming_forces set) whose belt starts to rotate:
# from 60 s on the overlap turns at 10 degrees a minute (0.00291 rad/s) for 6 minutes,
# 60 degrees in all: from its set place on the first roller to the second.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s) of 30 mm coal at 2 m/s throughout.
duration: 600.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: overlap_rotation, start: 60.0, duration: 360.0, rate: 0.0029088821}
