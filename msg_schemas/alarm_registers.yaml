# The supervisor's alarm registers: what a PLC or SCADA reads over Modbus TCP when the
# supervisor runs with alarm_server.enabled (alarm_server.address, .port, .unit_id).
#
# - Read with function 3 (read holding registers) or 4 (read input registers): one table,
#   addresses from 0 (protocol addresses; a PLC that counts 4x/3x registers from 1 adds 1).
# - Read-only: every other function, writes first of all, is answered with exception 01
#   (illegal function) and changes nothing. Nothing in the suite writes to a PLC either.
# - Each register is big-endian; a 32-bit value takes two registers, high word first.
#   float32 is IEEE 754; NaN means "none yet" (the flags say the same as bits).
# - Levels are diagnostic_msgs/DiagnosticStatus numbers: 0 OK, 1 WARN, 2 ERROR, 3 STALE.
# - Refreshed at every incident transition and every diagnostic_period; heartbeat counts
#   the periods, so a PLC that sees it stop for a few periods knows the monitor is dead or
#   hung. The table also goes when the supervisor stops (connections close).
# - Gauge slots: the supervisor's `gauges` parameter in its order, then gauges learnt from
#   traffic as they first appear; fixed until the supervisor restarts. The slot of each
#   gauge is in the supervisor's diagnostics (status "/supervisor: alarm_server",
#   values slot_0, slot_1, ...). Slot k starts at first_address + k * stride.
#
# Generated from pipe_conveyor_monitor/fieldbus/alarm_registers.py; a test holds the two
# together.
map_version: 1
register_count: 288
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
  description: this map's version (1)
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
  description: worst level of the open incidents (0 when none)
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
gauges:
  first_address: 32
  stride: 8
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
    description: worst level of the gauge's open incidents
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
      (the force is the converter''s full scale, not the load)'
