# config/virtual_rig/study_rig.yaml with a 24 m column of 10 mm spheres and 1000 s of belt:
# the sweep docs/virtual_rig.md shows refused before anything runs
belt:
  friction: 0.5
  poisson_ratio: 0.47
  restitution: 0.45
  rolling_friction: 0.05
  shear_modulus: 2670000.0
belt_speed: 2.0
column:
  height: 24.0
  packing_fraction: 0.66
mass_flow: 166.6667
material:
  density: 1200.0
  friction: 0.6
  poisson_ratio: 0.28
  restitution: 0.5
  rolling_friction: 0.05
  shear_modulus: 1980000000.0
name: study_rig
patch:
  angle: 1.5707963267948966
  bottom: 11.95
  top: 12.05
reference:
  diameters:
  - 0.01
  - 0.02
  - 0.03
  - 0.04
  - 0.05
  forces:
  - 31.5
  - 44.9
  - 57.2
  - 64.3
  - 70.1
  label: study's DEM (rated 600 t/h)
seed: 1
sizes:
  diameters:
  - 0.01
  spread: 0.05
stiffness_scaling:
  shear_modulus: 200000.0
time:
  belt: 1000.0
  sample_period: 0.01
  settle: 1.5
  steady_from: 1.0
  step: 0.0003
tube:
  belt_thickness: 0.01
  inner_diameter: 0.25
