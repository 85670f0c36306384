"""The supervisor's alarm registers, polled by a pymodbus client as the plant's PLC would
while the whole suite runs a lump scenario; and an alarm address the supervisor cannot bind.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import resource
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from loopback import HOST, free_port
from modbus_frames import answer, request
from model_probe import values
from pymodbus.client import ModbusTcpClient
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from scenario_files import lump_scenario
from suite_run import start_suite
from waiting import wait_until

from pipe_conveyor_monitor.fieldbus.alarm_registers import MAP_VERSION
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.process

UNIT = 1
ILLEGAL_FUNCTION = 1
OK, WARN, ERROR = 0, 1, 2
FLOAT32 = ModbusTcpClient.DATATYPE.FLOAT32
UINT32 = ModbusTcpClient.DATATYPE.UINT32


@dataclasses.dataclass(frozen=True)
class Read:
    """One poll: when it was sent (monotonic s) and what the registers said."""

    sent: float
    map_version: int
    heartbeat: int
    level: int
    incident_count: int
    predicted: float
    exceeds_prediction: int
    gauge_level: int
    gauge_exceeds_prediction: int
    measured: float


class Plc:
    """Polls the header and gauge slot 0 in one read (function 4), on a thread of its own."""

    def __init__(self, port: int) -> None:
        self.reads: list[Read] = []
        self._client = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.wait(0.005):
            sent = time.monotonic()
            response = self._client.read_input_registers(0, count=40, device_id=UNIT)
            assert not response.isError(), response
            r = list(response.registers)

            def f32(a: int, r: list[int] = r) -> float:
                value = ModbusTcpClient.convert_from_registers(r[a : a + 2], FLOAT32)
                assert isinstance(value, float)
                return value

            count = ModbusTcpClient.convert_from_registers(r[4:6], UINT32)
            assert isinstance(count, int)
            self.reads.append(
                Read(sent, r[0], r[1], r[2], count, f32(8), r[11], r[34], r[36], f32(32))
            )

    def after(self, moment: float) -> list[Read]:
        return [read for read in list(self.reads) if read.sent > moment]

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._client.close()


def test_the_plc_reads_the_warning_as_it_opens_and_clears_and_cannot_write(
    ros: RosHarness, tmp_path: Path
) -> None:
    port = free_port()
    scenario = lump_scenario(
        tmp_path / "lump.yaml", duration=7.0, lump_start=2.5, lump_duration=2.0
    )
    run = start_suite(
        ros,
        scenario,
        tmp_path / "recordings",
        [
            Parameter("alarm_server.enabled", value=True),
            Parameter("alarm_server.port", value=port),
            Parameter("diagnostic_period", value=0.5),
            Parameter("stale_timeout", value=60.0),  # no staleness while the suite stops
        ],
    )
    arrivals: dict[str, float] = {}

    def arrived(status: DiagnosticStatus) -> None:
        if values(status)["rule"] == "exceeds_prediction":
            arrivals.setdefault(values(status)["state"], time.monotonic())

    ros.node("events").create_subscription(
        DiagnosticStatus, "/supervisor/overload", arrived, EVENT_QOS
    )
    plc = Plc(port)
    try:
        ros.spin_until(lambda: "opened" in arrivals, awaiting="the overload", timeout_s=15.0)
        ros.spin_until(lambda: len(plc.after(arrivals["opened"])) >= 3, awaiting="reads")
        writer = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
        assert writer.connect()
        for address, value in ((0, 99), (2, OK)):  # map version; the warning itself
            refused = writer.write_register(address, value, device_id=UNIT)
            assert refused.isError()
            assert refused.exception_code == ILLEGAL_FUNCTION
        wrote = time.monotonic()
        writer.close()
        ros.spin_until(lambda: "cleared" in arrivals, awaiting="the clearing", timeout_s=15.0)
        ros.spin_until(lambda: len(plc.after(arrivals["cleared"])) >= 3, awaiting="reads")
    finally:
        plc.close()

    # the table changes before the event is published: the first read sent after the event
    # arrived says WARN, with the values that opened it; it stays WARN until the clearing
    during = [r for r in plc.after(arrivals["opened"]) if r.sent < arrivals["cleared"]]
    assert during[0].level == during[0].exceeds_prediction == WARN
    assert during[0].measured / during[0].predicted > 1.2
    warned = list(itertools.takewhile(lambda r: r.level == WARN, during))
    assert all(r.level == OK for r in during[len(warned) :])  # no WARN after the OK
    assert all(r.gauge_level == r.gauge_exceeds_prediction == WARN for r in warned)
    assert all(r.incident_count == 1 for r in during)
    # the writes changed nothing
    assert all(r.map_version == MAP_VERSION for r in plc.reads)
    assert plc.after(wrote)[0].level == WARN
    after = plc.after(arrivals["cleared"])
    assert all(r.level == r.gauge_level == OK and r.incident_count == 1 for r in after)
    assert all(math.isfinite(r.measured) and r.predicted > 0.0 for r in after)
    # the heartbeat counts the diagnostic periods, one at a time
    beats = [r.heartbeat for r in plc.reads]
    assert all(0 <= b - a <= 1 for a, b in itertools.pairwise(beats))
    assert beats[-1] - beats[0] >= 4  # the scenario's 7 s hold 14 periods of 0.5 s
    run.stop_publishers()


def test_an_alarm_address_in_use_is_an_error_and_monitoring_goes_on(
    ros: RosHarness,
) -> None:
    port = free_port()
    with socket.create_server((HOST, port)):
        statuses: list[DiagnosticStatus] = []
        ros.node("listener").create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
        )
        ros.add(
            SupervisorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("alarm_server.enabled", value=True),
                    Parameter("alarm_server.port", value=port),
                    Parameter("recording.enabled", value=False),
                    Parameter("diagnostic_period", value=0.2),
                ],
            )
        )

        def latest(part: str) -> DiagnosticStatus | None:
            named = [s for s in statuses if s.name == f"/supervisor: {part}"]
            return named[-1] if named else None

        def level(part: str) -> bytes | None:
            status = latest(part)
            return None if status is None else status.level

        # detection goes on: without a measurement for stale_timeout it is STALE
        ros.spin_until(
            lambda: level("alarm_server") == bytes([ERROR]) and level("overload") == bytes([3]),
            awaiting="the alarm server's error and the overload status STALE",
        )
        alarm_server = latest("alarm_server")
        assert alarm_server is not None
        assert alarm_server.message == (
            f"cannot listen on {HOST}:{port}: Address already in use; trying again every 5 s"
        )
        assert values(alarm_server)["slot_0"] == "gauge_0"


@contextlib.contextmanager
def supervisor_at_file_limit(
    tmp_path: Path, port: int, files: int, *arguments: str
) -> Iterator[Path]:
    """The supervisor command with its alarm server on ``port``, allowed ``files`` open
    files (RLIMIT_NOFILE), until the block ends (then SIGTERM: it must exit 0); yields the
    file its standard error goes to.
    """
    errors = tmp_path / "stderr.txt"

    def at_the_limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (files, files))

    with errors.open("w") as stderr:
        supervisor = subprocess.Popen(
            [
                str(Path(sys.prefix) / "bin" / "supervisor"),
                "--ros-args",
                "-p",
                "alarm_server.enabled:=true",
                "-p",
                f"alarm_server.port:={port}",
                "-p",
                f"recording.directory:={tmp_path / 'recordings'}",
                *arguments,
            ],
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            preexec_fn=at_the_limit,  # noqa: PLW1509 (only setrlimit, before exec)
        )
    try:
        wait_until(lambda: listening(port), awaiting="the alarm server", timeout_s=30.0)
        yield errors
        assert supervisor.poll() is None, errors.read_text()
    finally:
        supervisor.terminate()
        supervisor.wait(timeout=30)
    assert supervisor.returncode == 0, errors.read_text()


def test_a_thousand_idle_connections_never_lock_the_plc_out(tmp_path: Path) -> None:
    """The supervisor command at the common limit of 1024 open files, 1100 idle connections
    to its alarm server (a scanner, a misconfigured HMI): a PLC connecting afterwards is
    answered, and the supervisor's standard error does not flood.
    """
    port = free_port()
    with (
        supervisor_at_file_limit(tmp_path, port, 1024) as errors,
        contextlib.ExitStack() as idle,
    ):
        before = errors.stat().st_size
        for _ in range(1100):
            idle.enter_context(socket.create_connection((HOST, port), timeout=5.0))
        # the PLC's socket is the 1101st of this process: read by hand, not with select()
        with socket.create_connection((HOST, port), timeout=1.0) as plc:
            plc.sendall(request(UNIT, bytes([4, 0, 0, 0, 1])))
            assert answer(plc) == request(UNIT, bytes([4, 2, 0, MAP_VERSION]))  # the version
        grown = errors.stat().st_size - before
    assert grown < 4096, errors.read_text()[-4096:]


def test_running_out_of_files_to_accept_with_is_said_once_not_flooded(tmp_path: Path) -> None:
    """A connection cap set above what the file limit allows (256 clients, 128 files): the
    accepts that fail are counted and said once, the process lives, and accepting resumes
    when the clients go.
    """
    port = free_port()
    limits = ("-p", "alarm_server.max_connections:=256")
    with supervisor_at_file_limit(tmp_path, port, 128, *limits) as errors:
        before = errors.stat().st_size
        with contextlib.ExitStack() as idle:
            for _ in range(300):  # the backlog fills: do not wait for them
                idle.enter_context(connecting(port))
            wait_until(
                lambda: "Too many open files (counted from now on" in errors.read_text(),
                awaiting="the failure said",
            )
        wait_until(lambda: listening(port), awaiting="accepting again")
        wait_until(
            lambda: "alarm server: accepting clients again" in errors.read_text(),
            awaiting="the recovery said",
        )
        grown = errors.stat().st_size - before
    assert errors.read_text().count("alarm server: socket.accept() out of system resource") == 1
    assert grown < 4096, errors.read_text()[-4096:]


def connecting(port: int) -> socket.socket:
    """A connection to ``port`` on its way (non-blocking: the server may not accept it)."""
    connection = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    connection.setblocking(False)
    connection.connect_ex((HOST, port))
    return connection


def listening(port: int) -> bool:
    try:
        with socket.create_connection((HOST, port), timeout=0.5):
            return True
    except OSError:
        return False
