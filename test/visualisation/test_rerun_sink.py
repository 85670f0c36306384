"""The rerun sink's .rrd read back with rerun's own API."""

from __future__ import annotations

from pathlib import Path

import pytest
from loopback import free_port
from rrd_files import column_values, read_rrd
from waiting import wait_until

from pipe_conveyor_monitor.visualisation.rerun_sink import (
    TIMELINE,
    RerunSettings,
    RerunSink,
    SinkMode,
)

pytestmark = pytest.mark.unit

T0 = 1_765_000_000_000_000_000


def test_the_saved_recording_holds_the_force_series_as_logged(tmp_path: Path) -> None:
    path = tmp_path / "monitor.rrd"
    sink = RerunSink(RerunSettings(mode=SinkMode.SAVE, path=path))
    measured = [30.0 + 0.5 * k for k in range(20)]
    for k, force in enumerate(measured):
        sink.measured_force("gauge_0", T0 + k * 10_000_000, force)
    sink.predicted_force(T0, 28.5, absolute_limit=150.0)
    sink.warning(T0 + 100_000_000, "exceeds_prediction on gauge_0", "WARN")
    sink.close()
    assert sink.failure is None
    table = read_rrd(path)
    assert column_values(table, "/conveyor/force/measured/gauge_0") == measured
    assert column_values(table, "/conveyor/force/predicted") == [28.5]
    assert column_values(table, "/conveyor/force/absolute_limit") == [150.0]
    stamps = [int(t.value) for t in table.column(TIMELINE).to_pylist() if t is not None]
    assert min(stamps) == T0  # the timeline is the message stamps


def test_a_sink_that_cannot_start_keeps_the_reason_and_logs_nothing(tmp_path: Path) -> None:
    blocker = tmp_path / "occupied"
    blocker.write_text("not a directory", encoding="utf-8")
    sink = RerunSink(RerunSettings(mode=SinkMode.SAVE, path=blocker / "monitor.rrd"))
    assert sink.failure is not None
    assert sink.failure.startswith("rerun save:")
    sink.measured_force("gauge_0", T0, 1.0)  # no exception
    sink.close()


def test_no_sink_is_inactive_and_silent() -> None:
    sink = RerunSink(RerunSettings())
    assert not sink.active
    sink.measured_force("gauge_0", T0, 1.0)
    sink.close()
    assert sink.failure is None


def listening_addresses(port: int) -> set[str]:
    """Local addresses (hex, as the kernel lists them) listening on TCP ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text(encoding="ascii").splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(":", 1)
            if fields[3] == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.add(address)
    return found


def test_serve_binds_the_viewer_to_loopback_only() -> None:
    grpc_port, web_port = free_port(), free_port()
    sink = RerunSink(RerunSettings(mode=SinkMode.SERVE, grpc_port=grpc_port, web_port=web_port))
    try:
        wait_until(
            lambda: bool(listening_addresses(grpc_port) and listening_addresses(web_port)),
            awaiting="the viewer listening",
        )
        sink.measured_force("gauge_0", T0, 1.0)
        loopback = "0100007F"  # 127.0.0.1
        assert listening_addresses(grpc_port) == {loopback}
        assert listening_addresses(web_port) == {loopback}
        assert sink.failure is None
        viewer = sink.viewer_pid
    finally:
        sink.close()
    assert viewer is not None
    assert not Path(f"/proc/{viewer}").exists()  # the viewer ended with the sink


def test_a_stations_pattern_is_saved_beside_the_forces(tmp_path: Path) -> None:
    path = tmp_path / "station.rrd"
    sink = RerunSink(RerunSettings(mode=SinkMode.SAVE, path=path), stations=("station_3",))
    offsets = [0.01 * k for k in range(10)]
    for k, offset in enumerate(offsets):
        sink.station(
            "station_3",
            T0 + k * 100_000_000,
            overlap_offset=offset,
            imbalance=0.1,
            rollers=[45.0 + k, 40.0, 40.0, 40.0, 40.0, 40.0],
        )
    sink.station("station_3", T0 + 10**9, overlap_offset=None, imbalance=None, rollers=[0.0] * 6)
    sink.close()
    assert sink.failure is None
    table = read_rrd(path)
    assert column_values(table, "/conveyor/station/station_3/overlap_offset") == offsets
    (bars,) = [n for n in table.column_names if n.startswith("/conveyor/station/station_3/rollers")]
    logged = [row for row in table.column(bars).to_pylist() if row is not None]
    assert len(logged) == 11
