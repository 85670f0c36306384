# The supervisor's alarm registers: what a PLC or SCADA reads over Modbus TCP when the
# supervisor runs with alarm_server.enabled (alarm_server.address, .port, .unit_id).
#
# - Read with function 3 (read holding registers) or 4 (read input registers): one table,
#   addresses from 0 (protocol addresses; a PLC that counts 4x/3x registers from 1 adds 1),
#   1 to 125 registers per read.
# - Read-only: every other function code, writes first of all, gets exception 01 (illegal
#   function) and changes nothing; a count outside 1-125 exception 03, a range beyond the
#   table exception 02, another unit id exception 0B (gateway target device failed to
#   respond), a broadcast (unit 0) no answer. Each refusal is counted (the supervisor's
#   "/supervisor: alarm_server" status). Nothing in the suite writes to a PLC either.
# - Each register is big-endian; a 32-bit value takes two registers, high word first.
#   float32 is IEEE 754; NaN means "none yet" (the flags say the same as bits).
# - Levels are diagnostic_msgs/DiagnosticStatus numbers: 0 OK, 1 WARN, 2 ERROR, 3 STALE,
#   rolled up as ros/diagnostics' aggregator does: a stale part never hides an ERROR, the
#   level is STALE only when every part is stale, and at least WARN when some are.
# - Every level register has a held twin (held_...): the most severe level it showed over
#   the last alarm_server.hold seconds (hold_ms), ERROR over STALE over WARN over OK, so a
#   PLC polling slower than an overload lasts still sees it. Alarm on the held level;
#   the live one says whether it is still going on.
# - health: bits for what keeps the belt from being watched (feed source down, prediction
#   or measurement stale, recording failing, inputs refused, a suite node missing).
# - Refreshed at every incident transition and every diagnostic_period; heartbeat counts
#   the periods, so a PLC that sees it stop for a few periods knows the monitor is dead or
#   hung. The table also goes when the supervisor stops (connections close).
# - Gauge slots: the supervisor's `gauges` parameter in its order, then gauges learnt from
#   traffic as they first appear; fixed until the supervisor restarts. The slot of each
#   gauge is in the supervisor's diagnostics (status "/supervisor: alarm_server",
#   values slot_0, slot_1, ...). Slot k starts at first_address + k * stride.
# - The station block (after the gauge slots): with a station configured (station.name),
#   its rules' levels (belt_rotation, station_imbalance) with their held twins and its
#   pattern (the overlap's offset from its set place, the imbalance, the mean and net
#   forces, the roller pressing most); all 0 without a station (flags bit 0 clear).
#
# Generated from pipe_conveyor_monitor/fieldbus/alarm_registers.py; a test holds the two
# together.
map_version: 3
register_count: 560
functions:
  '3': read holding registers
  '4': read input registers (same table)
levels:
  0: OK
  1: WARN
  2: ERROR
  3: STALE
header:
- address: 0
  name: map_version
  type: uint16
  registers: 1
  unit: '1'
  description: this map's version (3)
- address: 1
  name: heartbeat
  type: uint16
  registers: 1
  unit: '1'
  description: 'counts the supervisor''s diagnostic periods, wrapping from 65535 to 0: a count that stops
    means a dead or hung monitor'
- address: 2
  name: level
  type: uint16
  registers: 1
  unit: '1'
  description: 'detection''s parts (each gauge, the prediction, the feed) rolled up: the worst of OK,
    WARN, ERROR over the live parts, STALE only when every part is stale, at least WARN when some are'
- address: 3
  name: open_incidents
  type: uint16
  registers: 1
  unit: '1'
  description: incidents open now
- address: 4
  name: incident_count
  type: uint32
  registers: 2
  unit: '1'
  description: incidents opened since the supervisor started (a change means a new one)
- address: 6
  name: gauge_count
  type: uint16
  registers: 1
  unit: '1'
  description: gauge slots in use
- address: 7
  name: flags
  type: uint16
  registers: 1
  unit: '1'
  description: 'bit 0: a prediction has been received'
- address: 8
  name: predicted_force
  type: float32
  registers: 2
  unit: N
  description: 'latest predicted force (NaN: none yet)'
- address: 10
  name: level_absolute_limit
  type: uint16
  registers: 1
  unit: '1'
  description: level of the absolute_limit rule over its subjects (0 or 2)
- address: 11
  name: level_exceeds_prediction
  type: uint16
  registers: 1
  unit: '1'
  description: level of the exceeds_prediction rule over its subjects (0 or 1)
- address: 12
  name: level_overfeed
  type: uint16
  registers: 1
  unit: '1'
  description: level of the overfeed rule over its subjects (0 or 1)
- address: 13
  name: level_oversize
  type: uint16
  registers: 1
  unit: '1'
  description: level of the oversize rule over its subjects (0 or 1)
- address: 14
  name: level_stale_measurement
  type: uint16
  registers: 1
  unit: '1'
  description: level of the stale_measurement rule over its subjects (0 or 3)
- address: 15
  name: level_stale_prediction
  type: uint16
  registers: 1
  unit: '1'
  description: level of the stale_prediction rule over its subjects (0 or 3)
- address: 16
  name: held_level
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
- address: 17
  name: held_level_absolute_limit
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_absolute_limit of the last hold_ms
- address: 18
  name: held_level_exceeds_prediction
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_exceeds_prediction of the last hold_ms
- address: 19
  name: held_level_overfeed
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_overfeed of the last hold_ms
- address: 20
  name: held_level_oversize
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_oversize of the last hold_ms
- address: 21
  name: held_level_stale_measurement
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_stale_measurement of the last hold_ms
- address: 22
  name: held_level_stale_prediction
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level_stale_prediction of the last hold_ms
- address: 23
  name: health
  type: uint16
  registers: 1
  unit: '1'
  description: 'bit 0: feed_source_down; bit 1: prediction_stale; bit 2: measurement_stale; bit 3: recording_failing;
    bit 4: inputs_refused; bit 5: suite_node_missing'
- address: 24
  name: hold_ms
  type: uint16
  registers: 1
  unit: ms
  description: 'how long the held levels hold (alarm_server.hold; 0: they are the live ones)'
gauges:
  first_address: 32
  stride: 16
  slots: 32
  fields:
  - offset: 0
    name: measured_force
    type: float32
    registers: 2
    unit: N
    description: 'the gauge''s latest measured force used by detection (NaN: none yet); whether it is
      current is its level_stale_measurement'
  - offset: 2
    name: level
    type: uint16
    registers: 1
    unit: '1'
    description: every rule's incidents on the gauge rolled up (a station roller's gauge_drift and roller_out_of_band too), as level
  - offset: 3
    name: level_absolute_limit
    type: uint16
    registers: 1
    unit: '1'
    description: level of the absolute_limit rule on this gauge (0 or 2)
  - offset: 4
    name: level_exceeds_prediction
    type: uint16
    registers: 1
    unit: '1'
    description: level of the exceeds_prediction rule on this gauge (0 or 1)
  - offset: 5
    name: level_stale_measurement
    type: uint16
    registers: 1
    unit: '1'
    description: level of the stale_measurement rule on this gauge (0 or 3)
  - offset: 6
    name: flags
    type: uint16
    registers: 1
    unit: '1'
    description: 'bit 0: a measurement has been received; bit 1: the strain_sensor reports the gauge saturated
      (the force is the converter''s full scale, not the load); bit 2: the measured force is stale'
  - offset: 7
    name: held_level
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
  - offset: 8
    name: held_level_absolute_limit
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level_absolute_limit of the last hold_ms
  - offset: 9
    name: held_level_exceeds_prediction
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level_exceeds_prediction of the last hold_ms
  - offset: 10
    name: held_level_stale_measurement
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level_stale_measurement of the last hold_ms
station:
  first_address: 544
  fields:
  - offset: 0
    name: level
    type: uint16
    registers: 1
    unit: '1'
    description: the station's rules rolled up, its rollers' gauge_drift and roller_out_of_band with them, as level
  - offset: 1
    name: held_level
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
  - offset: 2
    name: level_belt_rotation
    type: uint16
    registers: 1
    unit: '1'
    description: level of the belt_rotation rule (and belt_rotation_rate) on the station (0 or 1)
  - offset: 3
    name: level_station_imbalance
    type: uint16
    registers: 1
    unit: '1'
    description: level of the station_imbalance rule on the station (0 or 1)
  - offset: 4
    name: held_level_belt_rotation
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level_belt_rotation of the last hold_ms
  - offset: 5
    name: held_level_station_imbalance
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level_station_imbalance of the last hold_ms
  - offset: 6
    name: flags
    type: uint16
    registers: 1
    unit: '1'
    description: 'bit 0: a station is configured; bit 1: its pattern is judged now (every roller heard,
      the belt carrying at least station.min_mean_force); bit 2: its rollers'' learned band holds now
      (roller_out_of_band is on)'
  - offset: 7
    name: strongest
    type: uint16
    registers: 1
    unit: '1'
    description: 'the roller pressing most above the ring''s median, its position in station.gauges from
      1 (0: no pattern)'
  - offset: 8
    name: overlap_offset
    type: float32
    registers: 2
    unit: rad
    description: 'the overlap''s angle from its set place, signed (NaN: no roller stands out, or no pattern)'
  - offset: 10
    name: imbalance
    type: float32
    registers: 2
    unit: '1'
    description: 'the net radial force over the rollers'' mean force (NaN: no pattern)'
  - offset: 12
    name: mean_force
    type: float32
    registers: 2
    unit: N
    description: 'the rollers'' mean force (NaN: no pattern)'
  - offset: 14
    name: net_force
    type: float32
    registers: 2
    unit: N
    description: 'the net radial force (NaN: no pattern)'
