# A six-roller station (the rig's simulated.forming_forces set) with its fourth roller
# misset by 2 N from 60 s to 180 s: it presses 2 N more and the first, opposite it, 2 N less.
# A net radial force of 0.09 of the rollers' mean, far below station_imbalance_limit: only
# the rollers' learned band sees it (config/simulated_station_band.yaml).
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s) of 30 mm coal at 2 m/s throughout.
duration: 240.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: misset_roller, start: 60.0, duration: 120.0, force: 2.0, gauges: [3]}
