# A six-roller station (the rig's simulated.forming_forces set) filled off-centre from 60 s
# to 240 s: 30 % more material towards the fourth roller (180 degrees), less opposite.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s) of 30 mm coal at 2 m/s throughout.
duration: 300.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: eccentric_fill, start: 60.0, duration: 180.0, factor: 0.3, angle: 3.14159265}
