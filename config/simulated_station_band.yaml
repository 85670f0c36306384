# the station's parameters of config/simulated_station.yaml with its rollers' band, learned by `calibrate --mcap recordings/station_normal/pipe_conveyor_supervisor_20261218T194509Z_000.mcap --stations --steady-for 60`
/**/strain_sensor:
  ros__parameters:
    gauges:
    - station_3_roller_1
    - station_3_roller_2
    - station_3_roller_3
    - station_3_roller_4
    - station_3_roller_5
    - station_3_roller_6
    force_gains:
    - 100000.0
    - 100000.0
    - 100000.0
    - 100000.0
    - 100000.0
    - 100000.0
    strain_offsets:
    - 0.00033
    - 0.00028
    - 0.00023
    - 0.00025
    - 0.0003
    - 0.00034
    sample_rate: 200.0
    cutoff_frequency: 20.0
    publish_rate: 20.0
    hardware_id: conveyor_3
    simulated:
      forming_forces:
      - 30.0
      - 25.0
      - 20.0
      - 22.0
      - 27.0
      - 31.0
      overlap_gain: 0.05
      overlap_angle: 0.0
/**/supervisor:
  ros__parameters:
    gauges:
    - station_3_roller_1
    - station_3_roller_2
    - station_3_roller_3
    - station_3_roller_4
    - station_3_roller_5
    - station_3_roller_6
    hardware_id: conveyor_3
    station:
      name: station_3
      gauges:
      - station_3_roller_1
      - station_3_roller_2
      - station_3_roller_3
      - station_3_roller_4
      - station_3_roller_5
      - station_3_roller_6
      overlap_angle: 0.0
      band:
        terms:
        - constant
        - fill_ratio
        coefficients:
        - 1.049667692514563
        - 0.0002296164707629167
        - 0.9998716716172864
        - -2.562393166083421e-05
        - 0.9994879520281371
        - 0.0006112142640108953
        - 0.9995319612550579
        - 0.0005654343446355181
        - 0.9997927156926683
        - 8.758264532104931e-05
        - 0.999746681059094
        - 0.00021995695654120073
        scatter:
        - 0.00030555155467458945
        - 0.0002833794522331906
        - 0.0
        - 4.0859419204469954e-05
        - 0.0001781046684148922
        - 0.0
        scatter_force:
        - 0.015006941184807578
        - 0.011477191137901315
        - 0.012913033064531317
        - 0.012485313952133703
        - 0.011747893103988055
        - 0.013698345352648205
        design:
        - 0.06318886570452861
        - -0.10622026823910267
        - -0.10622026823910267
        - 0.18822903160639848
        quantiles:
        - 2.3091553540699143
        - 2.521678816372906
        - 2.539672659960265
        - 2.4983867635157266
        - 2.471623843479082
        - 2.381721656675678
        independent_samples: 307
        fill_ratio_range:
        - 0.3819718634205488
        - 0.7299906723148266
        belt_speed_range: []
        confidence: 0.95
