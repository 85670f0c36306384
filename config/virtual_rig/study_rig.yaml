# The reference study's DEM experiment (raw coal in a 250 mm pipe belt conveyor's vertical
# section, belt at 2 m/s) on the virtual rig. SI units throughout.
#
#   virtual_rig config/virtual_rig/study_rig.yaml
#
# Two corrections to the study's setup, without which it cannot run:
# 1. Time step. The study used 3e-4 s. At its own coal stiffness (shear modulus 1.98 GPa)
#    the Rayleigh critical step of a 10 mm sphere is about 1.3e-5 s: 3e-4 s is about 23 x
#    that. Run so, LAMMPS lost 7,791 of 11,964 spheres from the box in 600 steps. The rig
#    keeps the step and softens the coal instead (stiffness_scaling below, 2e5 Pa: the step
#    is then 0.24 x critical); every output records it. Softening leaves the frictions and
#    the weight as they were (they set the force with the belt running) and changes
#    overlaps and contact times (and with them the bed at rest).
# 2. Particle count. The study used 12,000 spheres for its 1 m column at every size; 12,000
#    spheres of 10 mm fill about 0.25 m of the tube, and from 20 mm up they hold more solid
#    than the tube holds in 1 m. The rig sizes the count from the column height and the
#    packing (about 62,000 spheres at 10 mm, 500 at 50 mm) and states the count it used.
name: study_rig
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
  height: 1.0               # m, filling height h
  packing_fraction: 0.66    # solid share of the settled bed, to size the count (the rig
                            # measured 0.65-0.67 for these softened spheres; 0.6 left the
                            # column at 0.9 m)
mass_flow: 166.6667         # kg/s: the rated 600 t/h the study's DEM stands for
sizes:
  diameters: [0.010, 0.020, 0.030, 0.040, 0.050]   # m, one case each
  spread: 0.05              # each case's spheres within +-5 % of its size (no crystal)
patch:                      # the gauge: a quarter of the tube, 0.1 m tall, at mid-height
  angle: 1.5707963267948966 # rad (90 degrees), centred on +x
  bottom: 0.45              # m above the floor
  top: 0.55                 # m
time:
  step: 3.0e-4              # s, the study's step
  settle: 1.5               # s of the bed settling with the belt at rest
  belt: 5.0                 # s of the belt running
  steady_from: 1.0          # s after the belt starts: the steady window's start
  sample_period: 0.01       # s, each force sample the mean over this period
stiffness_scaling:
  shear_modulus: 2.0e5      # Pa: the coal as simulated (see 1. above)
seed: 1
reference:
  label: "study's DEM (rated 600 t/h)"
  diameters: [0.010, 0.020, 0.030, 0.040, 0.050]
  forces: [31.5, 44.9, 57.2, 64.3, 70.1]
