/**/strain_sensor:
  ros__parameters:
    cutof_frequency: 20.0
