# A 40 s run on the study rig with one overload incident: a surge of oversize lumps.
# Format: pipe_conveyor_monitor/acquisition/sources/scenario.py. SI units, times in s.
# Feed 300 t/h (83.3 kg/s, fill ratio 0.71 at 2 m/s, under the 0.75 limit) of 30 mm coal.
duration: 40.0
feed:
  - {time: 0.0, particle_size: 0.03, mass_flow: 83.3}
  - {time: 20.0, particle_size: 0.08, mass_flow: 83.3}   # oversize lumps (> max_lump_size)
  - {time: 30.0, particle_size: 0.03, mass_flow: 83.3}
events:
  - {kind: nan_burst, start: 8.0, duration: 0.2, gauges: [0]}   # converter glitch
  - {kind: dropout, start: 12.0, duration: 0.5}                  # acquisition lost
  - {kind: lump, start: 22.0, duration: 3.0, force: 40.0}        # a lump wedged at the gauge
  - {kind: surge, start: 26.0, duration: 2.0, factor: 1.5}
  - {kind: saturation, start: 34.0, duration: 0.3, gauges: [0]}
