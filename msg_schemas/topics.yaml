# Topic contract of pipe_conveyor_monitor. Names are relative (a namespace moves them)
# unless they start with '/'. Units are SI (REP 103); "1" means dimensionless.
# test/nodes/test_topic_contract.py checks every node against this file through the graph.
qos_profiles:
  stream: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
  # sensor data: best effort; deep enough for one read's burst (fast TDMS replay, many gauges)
  sensor: {reliability: best_effort, durability: volatile, history: keep_last, depth: 1000}
  # events: a late subscriber (a viewer, a recorder) still gets the last ones
  events: {reliability: reliable, durability: transient_local, history: keep_last, depth: 10}

topics:
  - name: feed/particle_size
    type: std_msgs/msg/Float64
    publishers: [plant_feed, external]   # the plant's feed (plant_feed: fixed or from the PLC), or a scenario
    subscribers: [lateral_force_model, strain_sensor, supervisor]   # strain_sensor: simulated source only
    qos: stream
    units: m
    fields:
      data: "particle (lump) size d of the feed, m; the model drops and counts a value outside (0, inner_diameter); the supervisor refuses one that is not finite or not above 0"

  - name: feed/mass_flow
    type: std_msgs/msg/Float64
    publishers: [plant_feed, external]
    subscribers: [lateral_force_model, strain_sensor, supervisor]   # strain_sensor: simulated source only
    qos: stream
    units: kg/s
    fields:
      data: "mass flow of the feed, kg/s; the model drops and counts a value outside [0, 10 x rho x 20 m/s x pi D1^2 / 4] (ten full tubes at the fastest belt)"

  - name: belt/speed
    type: std_msgs/msg/Float64
    publishers: [plant_feed, external]   # optional; parameter belt_speed until it arrives
    subscribers: [lateral_force_model, strain_sensor, supervisor]   # strain_sensor: simulated source only
    qos: stream
    units: m/s
    fields:
      data: "belt speed v, m/s; the model drops and counts a value outside [0.01, 20] (the belt_speed parameter's range)"

  - name: model/lateral_force
    type: geometry_msgs/msg/WrenchStamped
    publishers: [lateral_force_model]
    subscribers: [supervisor]
    qos: stream
    units: N
    fields:
      header.stamp: receipt time of the newest feed input the prediction uses (ROS time)
      header.frame_id: the gauge frame the prediction is for (parameter frame_id)
      wrench.force.x: predicted lateral force on the belt at the gauge, N (never NaN; nothing is published when the model cannot predict)
      wrench.force.y: unused, 0
      wrench.force.z: unused, 0
      wrench.torque: unused, 0

  - name: model/lateral_force_interval
    type: geometry_msgs/msg/WrenchStamped
    publishers: [lateral_force_model]
    subscribers: [supervisor]   # recorded; prediction_tolerance auto takes force.y
    qos: stream
    units: N
    fields:
      header.stamp: that of the prediction it belongs to (model/lateral_force, published just before it)
      header.frame_id: that of the prediction
      wrench.force.x: half-width of the prediction's 95 % interval, N, from the calibration's covariance of Q and ln C (parameters uncertainty.*); published only with a prediction and only when the calibration had degrees of freedom (uncertainty.degrees_of_freedom > 0)
      wrench.force.y: half-width of a measurement's 95 % interval about the prediction, N, t sqrt(u^2 + sigma^2) times the prediction (sigma = uncertainty.measurement_scatter); the supervisor's prediction_tolerance auto is force.y over the prediction of the same stamp
      wrench.force.z: unused, 0
      wrench.torque: unused, 0

  - name: model/fill_ratio
    type: std_msgs/msg/Float64
    publishers: [lateral_force_model]
    subscribers: [supervisor]
    qos: stream
    units: "1"
    fields:
      data: share of the tube's inner cross-section the feed needs, m_dot / (rho v) / (pi D1^2 / 4); above 1 the tube cannot carry it

  - name: belt/strain
    type: geometry_msgs/msg/Vector3Stamped
    publishers: [strain_sensor]
    subscribers: [supervisor]
    qos: sensor
    units: "1"
    fields:
      header.stamp: acquisition time of the sample (the source's clock; a TDMS replay keeps the recorded times)
      header.frame_id: the gauge (parameter gauges); one message per gauge per sample at publish_rate
      vector.x: filtered strain along the gauge axis, dimensionless (m/m); samples that were not finite are not published
      vector.y: unused, 0
      vector.z: unused, 0

  - name: belt/lateral_force
    type: geometry_msgs/msg/WrenchStamped
    publishers: [strain_sensor]
    subscribers: [supervisor]
    qos: sensor
    units: N
    fields:
      header.stamp: "acquisition time of the sample, as belt/strain; the supervisor uses a measurement only if its stamp is not 0, lies within stamp_tolerance of its clock and is later than the gauge's previous one"
      header.frame_id: "the gauge, as belt/strain; the supervisor supervises only its gauges (parameter gauges)"
      wrench.force.x: measured lateral force k (strain - strain_0), N, with the plant calibration (force_gains, strain_offsets)
      wrench.force.y: unused, 0
      wrench.force.z: unused, 0
      wrench.torque: unused, 0

  - name: /diagnostics
    type: diagnostic_msgs/msg/DiagnosticArray
    publishers: [lateral_force_model, plant_feed, strain_sensor, supervisor]
    subscribers: [supervisor]
    qos: stream
    units: ""
    fields:
      header.stamp: time of the report (ROS time)
      status[].level: "lateral_force_model: 0 OK, 1 WARN, 2 ERROR (model cannot predict, by the defect's class name; or no feed yet), 3 STALE (an input in use older than feed_timeout: nothing is predicted then). strain_sensor, per gauge: 0 OK, 1 WARN (saturated samples, or non-finite samples above max_dropped_fraction, or the zero in doubt: not tared, a kept tare not usable, a tare not kept), 2 ERROR (source down, with the reason; or no samples yet), 3 STALE (no samples for stale_timeout). supervisor overload: its parts rolled up as diagnostic_aggregator does (STALE only when every part is stale, at least WARN when some are, never over an ERROR); node <name>: 0 OK, 3 STALE (silent on /diagnostics for node_timeout)"
      status[].name: "<node's fully qualified name>: lateral force prediction | ...: gauge <frame_id> | ...: feed | ...: overload | ...: inputs | ...: recording | ...: rerun | ...: node <name> | ...: alarm_server"
      status[].hardware_id: parameter hardware_id (the conveyor)
      status[].message: what the level means now
      status[].values: "lateral_force_model: particle_size_m, mass_flow_kg_s, belt_speed_m_s, belt_speed_measured, fill_ratio, predicted_force_n, interval_half_width_n, measurement_half_width_n, dropped_inputs, last_rejected_input, <input>_from, last_input_s_ago, last_output_s_ago. strain_sensor: source, zero (where the zero offsets come from), samples, non_finite_samples, saturated_samples (since the previous report), latest_force_n, filter_restarts, last_input_s_ago, last_output_s_ago, dropped_feed_inputs (simulated rig). plant_feed feed: source, <quantity>, <quantity>.latest, <quantity>.dropped, last_input_s_ago, last_output_s_ago. supervisor overload: open_incidents, incidents, stale (the stale parts), predicted_force_n, measured_force_n.<gauge>, absolute_limit_n, prediction_tolerance (the one in force; for auto, whence: 'auto: 0.0821 (a measurement's 95 % interval)'); inputs (WARN while an input was refused, or a gauge's clock stepped, within input_fault_hold): refused.<subject>.<reason> counts (reasons unknown_gauge, not_finite, negative, not_positive, no_stamp, stamp_off_clock, stamp_not_later, malformed; subject a gauge, prediction, prediction_interval, fill_ratio, particle_size, or the topic of a malformed message, /clock among them), clock_steps.<gauge>, last_input_s_ago; node <name>: last_heard_s_ago, timeout_s, expected; recording (ERROR while writing fails; WARN when a topic lost more than recording.max_lost_fraction of its messages since the previous report, before the supervisor took them): file, files, written, not_written, lost.<topic>, reported_lost.<topic>; rerun: mode, failure"

  - name: supervisor/overload
    type: diagnostic_msgs/msg/DiagnosticStatus
    publishers: [supervisor]
    subscribers: [supervisor]
    qos: events
    units: ""
    fields:
      level: the rule's level when an incident opens (1 WARN, 2 ERROR, 3 STALE); 0 OK when it closes
      name: "<supervisor's fully qualified name>: <rule> on <subject> (rule absolute_limit, exceeds_prediction, overfeed, oversize, stale_measurement, stale_prediction, belt_rotation, belt_rotation_rate, station_imbalance, gauge_drift, roller_out_of_band; subject a gauge frame, feed, prediction, measurement or a station)"
      message: "the incident in words, e.g. 'exceeds_prediction on gauge_0: measured 92.1 N is 1.91 x the predicted 48.2 N (limit 1.20 x)'"
      hardware_id: parameter hardware_id (the conveyor)
      values: "rule, subject, state (opened | cleared | ended: closed by detection, the cause in the message: the clock went back, a learnt gauge let go), time_s, start_s, end_s (ROS time, s to the microsecond; stamps of the measurement for the force rules), peak, limit, measured_force_n, predicted_force_n, saturated (true when a reading at the opening or the peak was at the converter's full scale), ratio, detail (a station rule's: the overlap's angle, or the roller that stands out), run (the id of the publishing supervisor's run, as in the recording's conveyor record)"

  - name: station/pattern
    type: diagnostic_msgs/msg/DiagnosticStatus
    publishers: [supervisor]   # with a station (parameter station.name), every station.period
    subscribers: [supervisor]   # recorded
    qos: stream
    units: ""
    fields:
      level: "the station's rules rolled up: 0 OK, 1 WARN while belt_rotation or station_imbalance is open on it"
      name: "<supervisor's fully qualified name>: station <station.name>"
      message: "the pattern in words, or why there is none (a roller unheard within station.window)"
      hardware_id: parameter hardware_id (the conveyor)
      values: "judged (true while the rollers' mean force is at least station.min_mean_force), mean_force_n, net_force_n, net_angle_rad, imbalance (net over mean, 1), ovalisation_n (none with fewer than 5 rollers), overlap_angle_rad, overlap_offset_rad (from station.overlap_angle, signed), strongest (the roller pressing most above the ring's median), <gauge>_n (each roller's mean force over its baseline in the window), band (on, or off and why: no band learned, the feed outside the one learned on, no fill ratio heard), <gauge>_band (while the band is on: each roller's distance from its band's centre in half-widths of the band; above 1 outside); none where a value is not known"

  - name: station/net_force
    type: geometry_msgs/msg/Vector3Stamped
    publishers: [supervisor]   # with a station, every station.period
    subscribers: [supervisor]   # recorded
    qos: stream
    units: N
    fields:
      header.stamp: "the end of the window the rollers' forces are averaged over (ROS time)"
      header.frame_id: "the station (parameter station.name)"
      vector.x: "the net radial force's component along angle 0 (the first roller's direction by default), N"
      vector.y: "its component along angle pi / 2, N"
      vector.z: unused, 0

services:
  - name: strain_sensor/tare         # the node's private ~/tare
    type: std_srvs/srv/Trigger
    servers: [strain_sensor]
    fields:
      request: empty
      response.success: true when the last tare_window of filtered strain was steady (standard deviation <= tare_max_deviation on every gauge) and became strain_offsets
      response.message: "the new offsets (strain_offsets = [...]) or why the tare was refused"
