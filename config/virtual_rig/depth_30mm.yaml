# The depth law at one size: 30 mm coal in columns 0.25-5.25 m tall, the gauge at each
# column's mid-height, the force with the bed at rest and with the belt running against
# Janssen's saturation (eq. 7) and the weight the belt's friction carries. Otherwise
# study_protocol.yaml's rig. SI units.
#
#   virtual_rig config/virtual_rig/depth_30mm.yaml
#
# As in study_protocol.yaml: the coal softened to 2e5 Pa for the study's 3e-4 s step (1.),
# the tall columns' fall capped near 3 m/s while they settle (3.).
name: depth_30mm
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
  height: [0.25, 0.5, 1.0, 2.0, 3.5, 5.25]  # m, one case each: up to the 5.25 m that the
                            # study's 12,000 spheres of 30 mm stand (the 24 m of its 50 mm
                            # case would take 55,000 spheres of 30 mm)
  packing_fraction: 0.66    # solid share of the settled bed, to size the counts
mass_flow: 166.6667         # kg/s: the rated 600 t/h the study's DEM stands for
sizes:
  diameters: [0.030]        # m
  spread: 0.05              # each case's spheres within +-5 % of its size (no crystal)
patch:                      # the gauge: a quarter of the tube, 0.1 m tall, at mid-height
  angle: 1.5707963267948966 # rad (90 degrees), centred on +x
  length: 0.1               # m, centred on each case's column at mid-height
time:
  step: 3.0e-4              # s, the study's step
  settle: 2.0               # s of the bed settling with the belt at rest, after its fall
  fall_speed: 3.0           # m/s: the fall capped so (a drag while settling), study_protocol.yaml's 3.
  belt: 5.0                 # s of the belt running
  steady_from: 1.0          # s after the belt starts: the steady window's start
  sample_period: 0.01       # s, each force sample the mean over this period
stiffness_scaling:
  shear_modulus: 2.0e5      # Pa: the coal as simulated (see 1. above)
seed: 1
