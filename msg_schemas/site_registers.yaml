# The site's registers: what a PLC or SCADA reads over Modbus TCP from the site node when
# it runs with alarm_server.enabled (alarm_server.address, .port, .unit_id), for control
# systems without OPC UA. The same state as the site's OPC UA server and its /diagnostics.
#
# - The supervisor's map's conventions (alarm_registers.yaml): functions 3 and 4 read one
#   table from address 0, 1 to 125 registers per read; every other function, writes first of
#   all, is refused with an exception and changes nothing; big-endian registers, 32-bit
#   values high word first, float32 NaN for "none" (the flags say the same as bits).
# - Levels are diagnostic_msgs/DiagnosticStatus numbers (0 OK, 1 WARN, 2 ERROR, 3 STALE).
#   A conveyor silent for the site's stale_after is STALE, except that one last heard in
#   ERROR stays ERROR; its gauges go stale with it, under the same rule.
# - Every level has a held twin (held_level): the most severe level of the last
#   alarm_server.hold seconds (hold_ms), ERROR over STALE over WARN over OK. Alarm on it.
# - Conveyor slot k starts at conveyors.first_address + k * conveyors.stride; its gauge g at
#   that + conveyors.gauges.first_offset + g * conveyors.gauges.stride. A conveyor keeps its
#   slot while the site node runs: those named in the site's conveyors parameter first, in
#   their order, then as they are found (by name). Conveyors and gauges beyond the slots are
#   not on the map; the site's "/site: alarm_server" status names them (WARN) and gives
#   each slot's conveyor (values slot_0, slot_1, ...).
# - Refreshed on every status the site takes and every discovery_period; heartbeat counts
#   the periods, so a PLC that sees it stop knows the site node is dead or hung.
#
# Generated from pipe_conveyor_monitor/fieldbus/site_registers.py; a test holds the two
# together.
map_version: 1
register_count: 784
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
  description: 'counts the site''s discovery periods, wrapping from 65535 to 0: a count that stops means
    a dead or hung site node'
- address: 2
  name: level
  type: uint16
  registers: 1
  unit: '1'
  description: 'the conveyors rolled up (STALE: none found yet, or every one silent)'
- address: 3
  name: held_level
  type: uint16
  registers: 1
  unit: '1'
  description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
- address: 4
  name: conveyor_count
  type: uint16
  registers: 1
  unit: '1'
  description: conveyor slots in use
- address: 5
  name: hold_ms
  type: uint16
  registers: 1
  unit: ms
  description: 'how long the held levels hold (alarm_server.hold; 0: they are the live ones)'
conveyors:
  first_address: 16
  stride: 48
  slots: 16
  fields:
  - offset: 0
    name: level
    type: uint16
    registers: 1
    unit: '1'
    description: the conveyor's statuses rolled up; STALE when silent for stale_after or its supervisor
      is (never heard, or silent), except ERROR when last heard in ERROR
  - offset: 1
    name: held_level
    type: uint16
    registers: 1
    unit: '1'
    description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
  - offset: 2
    name: flags
    type: uint16
    registers: 1
    unit: '1'
    description: 'bit 0: heard at least once; bit 1: silent now (no status for stale_after); bit 2: its
      supervisor''s prediction is known; bit 3: its supervisor''s incident counts are known'
  - offset: 3
    name: open_incidents
    type: uint16
    registers: 1
    unit: '1'
    description: its supervisor's incidents open now
  - offset: 4
    name: incident_count
    type: uint32
    registers: 2
    unit: '1'
    description: incidents its supervisor opened since it started (a change means a new one)
  - offset: 6
    name: predicted_force
    type: float32
    registers: 2
    unit: N
    description: 'its supervisor''s latest predicted force (NaN: none yet)'
  - offset: 8
    name: heartbeat
    type: uint16
    registers: 1
    unit: '1'
    description: statuses the site heard from it, wrapping from 65535 to 0
  - offset: 9
    name: gauge_count
    type: uint16
    registers: 1
    unit: '1'
    description: gauge blocks in use
  gauges:
    first_offset: 10
    stride: 4
    slots: 8
    fields:
    - offset: 0
      name: measured_force
      type: float32
      registers: 2
      unit: N
      description: 'the gauge''s latest force (the supervisor''s, else the strain sensor''s; NaN: none)'
    - offset: 2
      name: level
      type: uint16
      registers: 1
      unit: '1'
      description: the gauge's strain sensor status and its supervisor's rules on it rolled up; stale
        with a silent conveyor or supervisor (ERROR stays ERROR)
    - offset: 3
      name: held_level
      type: uint16
      registers: 1
      unit: '1'
      description: most severe level of the last hold_ms (ERROR over STALE over WARN over OK)
