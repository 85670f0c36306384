# A six-roller station (the rig's simulated.forming_forces set) with its second roller
# misset from 60 s to 240 s: it presses 15 N more and the fifth, opposite it, 15 N less.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s) of 30 mm coal at 2 m/s throughout.
duration: 300.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: misset_roller, start: 60.0, duration: 180.0, force: 15.0, gauges: [1]}
