# Example: the model of conveyor 3, beside the station's strain_sensor, plant_feed and
# supervisor files: the study rig's calibration until `calibrate` writes the plant's (its
# --output file replaces this section), the conveyor's hardware id on its statuses.
/**/lateral_force_model:
  ros__parameters:
    hardware_id: conveyor_3
