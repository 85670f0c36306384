# A six-roller station (the rig's simulated.forming_forces set) whose third gauge's zero
# drifts from 60 s on: 2e-8 strain per s (2 mN/s on a gauge of 1e5 N per unit strain, 7 N an
# hour), whatever the load, while the belt and the rollers are sound.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s) of 30 mm coal at 2 m/s throughout.
duration: 3600.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: zero_drift, start: 60.0, duration: 3540.0, rate: 2.0e-8, gauges: [2]}
