# supervisor: every parameter written out at its default (a test holds this file to the
# declared table). SI units. Units and ranges: `ros2 param describe /supervisor <name>`,
# or the README.
/**/supervisor:
  ros__parameters:
    absolute_limit: 150.0             # N, measured force above which the belt is at risk (ERROR)
    prediction_tolerance: 0.2         # 1, measured may exceed predicted by this share (WARN);
                                      # auto: a measurement's 95 % interval from the model
    prediction_tolerance_floor: 0.05  # 1, the least tolerance auto takes
    debounce: 0.5                     # s, for how long before the WARN
    fill_ratio_limit: 0.75            # 1; design practice runs pipe conveyors at 71-77 % fill
    max_lump_size: 0.05               # m; the largest calibrated particle size
    stale_timeout: 2.0                # s
    hysteresis: 0.05                  # 1, share of a threshold to fall below it to clear
    belt_rotation_limit: 0.5235987755982988   # rad (30 degrees), overlap from its set place
    belt_rotation_debounce: 10.0      # s
    belt_rotation_rate_limit: 0.001454441043328608   # rad/s (5 degrees a minute), turning
    belt_rotation_rate_window: 120.0  # s, the turning rate is the offset's slope over this
    station_imbalance_limit: 0.35     # 1, net radial force over the rollers' mean force
    station_imbalance_debounce: 5.0   # s
    gauge_drift_limit: 3.0            # N, a station roller off its tare with the belt empty
    gauge_drift_debounce: 60.0        # s
    roller_band_debounce: 30.0        # s, a station roller outside its learned band
    gauges: [gauge_0]                 # frame ids supervised; [] learns them from traffic
    stamp_tolerance: 2.0              # s, stamp vs clock; beyond it a measurement is refused
    forget_gauge_after: 60.0          # s, a learnt gauge silent this long is let go
    input_fault_hold: 10.0            # s, the inputs status stays WARN this long after a refusal
    suite_nodes: [strain_sensor, lateral_force_model]  # must report on /diagnostics
    node_timeout: 5.0                 # s of silence on /diagnostics: the node is missing
    hardware_id: pipe_conveyor
    diagnostic_period: 1.0            # s
    recording:
      enabled: true
      all_topics: false               # also every other topic of the graph
      directory: recordings
      prefix: pipe_conveyor
      split_size: 536870912           # byte (512 MiB)
      split_duration: 3600.0          # s
      max_total_size: 10737418240     # byte (10 GiB) of this recorder's files; the oldest go
      max_age: 2592000.0              # s (30 days); 0: no limit
      incident_retention: 31536000.0  # s (365 days) a file holding an incident is kept
      max_lost_fraction: 0.0          # share lost before the supervisor took it: WARN above
      flush_period: 0.5               # s: what a crash can lose
    alarm_server:                     # the registers a PLC or SCADA reads (Modbus TCP, read-only)
      enabled: false
      address: 127.0.0.1              # 127.0.0.1: this machine only
      port: 5020                      # 502, the Modbus port, needs privileges
      unit_id: 1                      # others get exception 0B; broadcasts (0) no answer
      hold: 5.0                       # s the held levels hold; at least twice the PLC's poll
      max_connections: 16             # one more closes the connection idle the longest
      idle_timeout: 30.0              # s without a request: the client is disconnected
    rerun:
      mode: none                      # none | spawn | connect | save | serve
      url: rerun+http://127.0.0.1:9876/proxy
      path: recordings/monitor.rrd
      grpc_port: 9876
      web_port: 9090
    station:                          # the gauges as one idler station's rollers
      name: ""                        # empty: no station
      gauges: [""]                    # in order around the ring ([""]: none)
      angles: []                      # rad; empty: evenly spaced from 0
      overlap_angle: 0.0              # rad, where the overlap sits when the belt runs right
      baselines: []                   # N; empty: the gauges are tared with the belt empty
      window: 2.0                     # s, the rollers' forces averaged over this
      period: 0.5                     # s, of the pattern
      min_mean_force: 5.0             # N, below it (the belt empty) nothing is judged
      band:                           # the rollers' learned band (calibrate --mcap --stations)
        terms: [""]                   # [""]: no band learned, roller_out_of_band off
        coefficients: []              # 1, per roller its coefficient on each term
        scatter: []                   # 1, per roller: a share of the ring's force
        scatter_force: []             # N, per roller: a constant force
        design: []                    # 1, (X^T X)^-1 n / n', terms x terms
        quantiles: []                 # 1, per roller: its band's half-width in scatters
        independent_samples: 0        # n', the learning's samples worth of independent ones
        fill_ratio_range: []          # 1, low and high learned on
        belt_speed_range: []          # m/s, low and high learned on (empty: not heard)
        confidence: 0.95              # 1, the share of normal readings the band holds
