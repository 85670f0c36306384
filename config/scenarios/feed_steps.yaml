# A 34 s run for calibration from a recording: the feed steps through the study's five
# particle sizes, 6 s each, then back to 30 mm with a 40 N lump wedged at the gauge (the one
# incident); the acquisition drops out for 1 s at 14 s.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 40 kg/s (144 t/h, fill ratio 0.34 at 2 m/s).
duration: 34.0
feed:
  - {time: 0.0, particle_size: 0.01, mass_flow: 40.0}
  - {time: 6.0, particle_size: 0.02, mass_flow: 40.0}
  - {time: 12.0, particle_size: 0.03, mass_flow: 40.0}
  - {time: 18.0, particle_size: 0.04, mass_flow: 40.0}
  - {time: 24.0, particle_size: 0.05, mass_flow: 40.0}
  - {time: 30.0, particle_size: 0.03, mass_flow: 40.0}
events:
  - {kind: dropout, start: 14.0, duration: 1.0}
  - {kind: lump, start: 31.0, duration: 2.0, force: 40.0}
