# lateral_force_model parameters for the study's test rig (README, "The model"), SI units.
# fractal_dimension, scale and uncertainty were fitted with
#   calibrate config/calibration/study_rig_dem.csv --params-file config/lateral_force_model.yaml
# (test/tools/test_calibrate.py checks that this file still matches that fit).
/**/lateral_force_model:
  ros__parameters:
    # calibration (fitted)
    fractal_dimension: 2.49406    # Q, 1
    scale: 0.460476               # C, 1
    uncertainty:                  # the fit's covariance of (Q, ln C): the prediction's interval
      q_variance: 3.33399e-4              # 1
      q_log_scale_covariance: -7.53968e-4 # 1
      log_scale_variance: 1.81495e-3      # 1
      residual_scatter: 0.0234359         # s, relative, 1
      measurement_scatter: 0.0234359      # sigma, one measurement about the model (no replicates: s)
      degrees_of_freedom: 3               # 5 rows less 2; 0: no interval published
      fractal_dimension: 2.49406          # the Q and C of that fit (another: no interval)
      scale: 0.460476
    # plant
    inner_diameter: 0.25          # D1, m
    belt_thickness: 0.012         # m (not stated by the study; 8-16 mm is usual)
    filling_height: 1.0           # h, m
    bulk_density: 1200.0          # kg/m^3
    moisture_fraction: 0.0        # W, 1 (not stated by the study)
    dynamic_coefficient: 1.0      # k_g, 1
    material_friction: 0.6        # f1, coal-coal
    belt_friction: 0.5            # f2, coal-belt
    friction_ordering: walker     # eq. 2 radicand f1^2 - f2^2 (as published it is negative here)
    belt_speed: 2.0               # m/s, until belt/speed arrives
    # health (the feed limits, fill ratio and lump size, are the supervisor's)
    feed_timeout: 5.0             # s
    diagnostic_period: 1.0        # s
    hardware_id: pipe_conveyor
    frame_id: gauge_0
