# The rate law at one size: 30 mm coal, the tube's solid share 0.4, 0.7 and 1.0 over 1 m
# of tube (the mass flow follows: fill ratio x tube area x density x belt speed), the belt
# at 1 and 2 m/s. The model takes the force as proportional to the fill ratio, the belt
# speed entering only through it. Otherwise study_protocol.yaml's rig. SI units.
#
#   virtual_rig config/virtual_rig/rate_30mm.yaml
#
# As in study_protocol.yaml: the coal softened to 2e5 Pa for the study's 3e-4 s step (1.),
# the gauge at each column's mid-height (2.), the fall capped near 3 m/s (3.).
name: rate_30mm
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
belt_speed: [1.0, 2.0]      # m/s, one case each
column:
  fill_ratio: [0.4, 0.7, 1.0] # the tube's solid share, one case each (with each speed)
  section_length: 1.0       # m of tube that share fills: 0.4-1.0 x 0.049 m^2 of solid
  packing_fraction: 0.66    # solid share of the settled bed: the height it stands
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
