# The reference study's DEM protocol as it published it: 12,000 spheres at every size, so
# that the column's height follows from the count (0.19 m at 10 mm, 24 m at 50 mm), beside
# study_rig.yaml, which keeps the 1 m column and sizes the count from it. SI units.
#
#   virtual_rig config/virtual_rig/study_protocol.yaml
#
# Everything else is study_rig.yaml's, with four changes the count forces:
# 1. The time step is the study's 3e-4 s, made stable as in study_rig.yaml: the coal is
#    softened to 2e5 Pa (the study's 1.98 GPa needs a step 23 x shorter at 10 mm).
# 2. The gauge (0.1 m, a quarter of the tube) sits at each column's mid-height, as it does
#    in study_rig.yaml's 1 m column: at 0.45-0.55 m it would lie above the 10 mm column.
# 3. The spheres start loose, up to 70 m high at 50 mm. Falling freely they would land on
#    the bed at up to 30 m/s, where a softened sphere passes through another; a drag while
#    settling caps the fall near 3 m/s (fall_speed: the lightest sphere's speed, the
#    heaviest of +-5 % falls 1.35 x as fast), settling lasts the fall's time longer (and
#    2 s after it, not 1.5 s), and the drag is removed before the belt starts.
# 4. The tall columns take longer to run steady: after the belt starts the force holds at
#    100-140 N for 1.5 s at 40 mm and 80-97 N for 3 s at 50 mm, then turns intermittent.
#    The belt runs 15 s (it slides 30 m past the column, more than the tallest is high),
#    steady from 5 s.
name: study_protocol
tube:
  inner_diameter: 0.25      # m, D1
  belt_thickness: 0.01      # m (D2 = D1 + 2 x thickness, for eq. 7's expectation)
material:                   # raw coal
  density: 1200.0           # kg/m^3
  shear_modulus: 1.98e9     # Pa
  poisson_ratio: 0.28
  restitution: 0.5          # coal-coal
  friction: 0.6             # coal-coal, static
  rolling_friction: 0.05    # coal-coal
belt:                       # rubber belt: the tube wall
  shear_modulus: 2.67e6     # Pa
  poisson_ratio: 0.47
  restitution: 0.45         # coal-belt
  friction: 0.5             # coal-belt, static
  rolling_friction: 0.05    # coal-belt
belt_speed: 2.0             # m/s
column:
  spheres: 12000            # the study's count at every size: the column stands 0.19 m
                            # tall at 10 mm and 24 m at 50 mm
  packing_fraction: 0.66    # solid share of the settled bed: the height the count stands
                            # for (the rig measured 0.65-0.67 for these softened spheres)
mass_flow: 166.6667         # kg/s: the rated 600 t/h the study's DEM stands for
sizes:
  diameters: [0.010, 0.020, 0.030, 0.040, 0.050]   # m, one case each
  spread: 0.05              # each case's spheres within +-5 % of its size (no crystal)
patch:                      # the gauge: a quarter of the tube, 0.1 m tall, at mid-height
  angle: 1.5707963267948966 # rad (90 degrees), centred on +x
  length: 0.1               # m, centred on each case's column at mid-height
time:
  step: 3.0e-4              # s, the study's step
  settle: 2.0               # s of the bed settling with the belt at rest, after its fall
  fall_speed: 3.0           # m/s: the fall capped so (a drag while settling), see 3. above
  belt: 15.0                # s of the belt running (see 4. above)
  steady_from: 5.0          # s after the belt starts: the steady window's start
  sample_period: 0.01       # s, each force sample the mean over this period
stiffness_scaling:
  shear_modulus: 2.0e5      # Pa: the coal as simulated (see 1. above)
seed: 1
reference:
  - label: "study's DEM (rated 600 t/h)"
    diameters: [0.010, 0.020, 0.030, 0.040, 0.050]
    forces: [31.5, 44.9, 57.2, 64.3, 70.1]
  - label: "virtual rig, 1 m column (study_rig.yaml)"
    diameters: [0.010, 0.020, 0.030, 0.040, 0.050]
    forces: [24.01, 21.36, 21.89, 19.12, 19.35]
