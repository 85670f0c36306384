"""What a plant installs: ``make install``'s runtime venv (from a clean copy of the
checkout) and the systemd units in deploy/. systemd accepts the units, and the station
example runs as they start it, a process per node from that venv with the environment
file's settings and nothing of this shell's, against stand-ins of the station's transmitter
and PLC on loopback: each node says READY on the NOTIFY_SOCKET systemd would give it, every
force message published is recorded, a node killed leaves the others running and is
reported STALE, the survivors stop on SIGTERM with status 0, and the venv's ``review``
reads what they recorded.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from deployment import (
    CONFIGURED,
    DISCOVERY_ENVIRONMENT,
    DISCOVERY_SERVER,
    ENVIRONMENT,
    INSTALLED,
    NODES,
    STATION,
    TARGET,
    TEMPLATE,
    StationPorts,
    UnitProcess,
    environment_file,
    runtime_install,
    station_file,
    unit_settings,
    unit_variables,
)
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from loopback import HOST
from mcap_files import Recorded, read_with_rosbags
from modbus_server import LoopbackModbusServer
from pymodbus.client import ModbusTcpClient
from rclpy.serialization import deserialize_message
from rclpy.subscription import MessageInfo
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.units import seconds, stamp_ns
from pipe_conveyor_monitor.fieldbus.alarm_registers import HEADER_FIELDS, HealthBit
from pipe_conveyor_monitor.nodes.executors import with_message_info
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

pytestmark = [pytest.mark.process, pytest.mark.timeout(900)]  # make install: minutes

RUN_S = 20.0
BRIDGE_OUTPUT = 0.1  # mV/V on every gauge of the transmitter stand-in
FEED_REGISTERS = [1000, 200]  # the PLC's 100.0 t/h and 2.00 m/s (registers 100, 101)
STALE_TIMEOUT_S = 2.0  # the supervisor's default
DIAGNOSTIC_PERIOD_S = 1.0
NODE_TIMEOUT_S = 5.0  # the supervisor's default
OVERLOAD = "/supervisor: overload"
RUNTIME_SIZE_TARGET = 600e6  # bytes
NOT_AT_RUNTIME = ("rerun", "lammps", "pytest", "mypy", "rosbags", "hypothesis")
HEALTH = next(field.address for field in HEADER_FIELDS if field.name == "health")


@pytest.fixture(scope="module")
def runtime_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The plant PC's venv, made once for this module's tests."""
    return runtime_install(tmp_path_factory.mktemp("install"))


def test_the_runtime_install_holds_what_the_nodes_need_and_no_tool_of_development(
    runtime_venv: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    size = sum(p.lstat().st_size for p in runtime_venv.rglob("*") if not p.is_symlink())
    with capsys.disabled():
        print(f"\nruntime install (make install): {size / 1e6:.0f} MB")
    assert size <= RUNTIME_SIZE_TARGET
    python = str(runtime_venv / "bin" / "python")
    for module in NOT_AT_RUNTIME:
        found = subprocess.run([python, "-c", f"import {module}"], capture_output=True, check=False)
        assert found.returncode == 1, f"{module} is in the runtime install"
    configs = runtime_venv / "share" / "pipe_conveyor_monitor" / "config"
    assert {path.name for path in configs.glob("*.yaml")} >= set(STATION)


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze here")
def test_systemd_accepts_every_nodes_unit_and_the_target(
    runtime_venv: Path, tmp_path: Path
) -> None:
    units = [tmp_path / TARGET.name]
    shutil.copy(TARGET, units[0])
    (tmp_path / ENVIRONMENT.name).write_text(ENVIRONMENT.read_text("utf-8"), "utf-8")
    text = (
        TEMPLATE.read_text("utf-8")
        .replace(INSTALLED, str(runtime_venv))
        .replace(f"{CONFIGURED}/{ENVIRONMENT.name}", str(tmp_path / ENVIRONMENT.name))
    )
    for node in NODES:
        unit = tmp_path / f"pipe-conveyor-monitor@{node}.service"
        unit.write_text(text, "utf-8")
        units.append(unit)
    result = subprocess.run(
        ["systemd-analyze", "verify", *map(str, units)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_systemd_accepts_the_discovery_servers_unit(runtime_venv: Path, tmp_path: Path) -> None:
    environment = tmp_path / "discovery-server-0.env"
    environment.write_text(DISCOVERY_ENVIRONMENT.read_text("utf-8"), "utf-8")
    unit = tmp_path / "pipe-conveyor-discovery-server@0.service"
    unit.write_text(
        DISCOVERY_SERVER.read_text("utf-8")
        .replace(INSTALLED, str(runtime_venv))
        .replace(f"{CONFIGURED}/discovery-server-%i.env", str(environment)),
        "utf-8",
    )
    result = subprocess.run(
        ["systemd-analyze", "verify", str(unit)], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    assert (runtime_venv / "bin" / "discovery_server").is_file()


def test_the_units_run_as_a_dedicated_account_hardened_with_a_watchdog() -> None:
    unit = unit_settings()
    assert unit["Type"] == ["notify"]
    assert unit["WatchdogSec"] == ["30"]
    assert unit["User"] == unit["Group"] == ["pipe-conveyor"]
    assert unit["StateDirectory"] == ["pipe-conveyor-monitor"]
    for hardening in ("ProtectSystem", "ProtectHome", "NoNewPrivileges", "PrivateTmp"):
        assert hardening in unit
    assert unit["RestartPreventExitStatus"] == ["2"]  # a bad parameters file is not retried
    assert unit["KillSignal"] == ["SIGTERM"]
    assert environment_file()["ROS_DOMAIN_ID"] != "42"  # not the demo's domain


class PublishedForces:
    """Every ``belt/lateral_force`` message this process receives: (frame id, stamp in ns)
    per publisher with the publisher's sequence numbers, to tell what was published.
    """

    def __init__(self) -> None:
        self.messages: dict[bytes, dict[int, tuple[str, int]]] = {}

    def __call__(self, data: bytes, info: MessageInfo) -> None:
        gid, number = info["publisher_gid"], info["publication_sequence_number"]
        assert gid is not None
        assert number is not None
        message = deserialize_message(data, WrenchStamped)
        stamp = stamp_ns(message.header.stamp.sec, message.header.stamp.nanosec)
        self.messages.setdefault(bytes(gid["data"]), {})[int(number)] = (
            message.header.frame_id,
            stamp,
        )

    def frames(self) -> set[str]:
        """The gauges heard so far."""
        return {frame for numbers in self.messages.values() for frame, _ in numbers.values()}

    def heard(self) -> set[tuple[str, int]]:
        """Every message heard. A best-effort listener in a busy test process may miss some
        (its gaps show in the numbers), so it proves what was published, never all of it.
        """
        return {message for numbers in self.messages.values() for message in numbers.values()}


class Statuses:
    """The latest of every status on /diagnostics, by name: its level and values."""

    def __init__(self) -> None:
        self.latest: dict[str, tuple[int, dict[str, str]]] = {}

    def __call__(self, array: DiagnosticArray) -> None:
        for status in array.status:
            values = {pair.key: pair.value for pair in status.values}
            self.latest[status.name] = (level_of(status.level), values)

    def level(self, name: str) -> int | None:
        return self.latest[name][0] if name in self.latest else None

    def values(self, name: str) -> dict[str, str]:
        return self.latest[name][1] if name in self.latest else {}


def stale_subjects(values: dict[str, str]) -> set[str]:
    """The parts the supervisor's overload status names stale."""
    return set(values.get("stale", "none").split(", ")) - {"none"}


def level_of(level: int | bytes) -> int:
    """A status level as rosbags (an int) or rclpy (one byte) decodes it."""
    return level if isinstance(level, int) else int.from_bytes(level, "little")


def alarm_health(port: int) -> int:
    """The supervisor's health word, read as the PLC reads it."""
    client = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
    try:
        response = client.read_holding_registers(0, count=32, device_id=1)
        assert not response.isError(), response
        return int(response.registers[HEALTH])
    finally:
        client.close()


def every_force_heard_is_recorded(
    recorded: list[Recorded], published: PublishedForces, gauges: list[str]
) -> set[tuple[str, int]]:
    """Check the recording's forces against what this test heard and what the supervisor
    counted lost; the recorded (gauge, stamp in ns) pairs.
    """
    forces = [r.message for r in recorded if r.topic == "/belt/lateral_force"]
    stamps = {
        (f.header.frame_id, stamp_ns(f.header.stamp.sec, f.header.stamp.nanosec)) for f in forces
    }
    heard = published.heard()
    recording_statuses = [
        status
        for r in recorded
        if r.topic == "/diagnostics"
        for status in r.message.status
        if status.name == "/supervisor: recording"
    ]
    assert recording_statuses
    # the supervisor's own count of the forces it missed, by the publishers' sequence numbers
    assert not [
        pair.value
        for status in recording_statuses
        for pair in status.values
        if pair.key in ("lost./belt/lateral_force", "reported_lost./belt/lateral_force")
    ]
    for gauge in gauges:  # heard from every gauge over the run (stamps at acquisition: the
        # chain's lag under load shifts the ends)
        gauge_stamps = [stamp for frame, stamp in heard if frame == gauge]
        assert seconds(max(gauge_stamps) - min(gauge_stamps)) >= 0.9 * RUN_S
    # every force this test heard while the supervisor recorded that gauge is in the file
    # (before the first one it recorded, discovery had matched this listener first)
    recorded_span = {
        gauge: (min(t for g, t in stamps if g == gauge), max(t for g, t in stamps if g == gauge))
        for gauge in gauges
    }
    while_recording = {
        (gauge, t) for gauge, t in heard if recorded_span[gauge][0] <= t <= recorded_span[gauge][1]
    }
    assert while_recording - stamps == set()
    return stamps


def test_the_station_runs_as_its_units_start_it_and_a_killed_node_is_reported_stale(
    ros: RosHarness, runtime_venv: Path, tmp_path: Path
) -> None:
    ports = StationPorts()
    plant = station_file(tmp_path, ports)
    gauges = [f"station_3_roller_{k}" for k in range(1, 7)]
    published, statuses = PublishedForces(), Statuses()
    listener = ros.node("listener")
    listener.create_subscription(
        WrenchStamped, "belt/lateral_force", with_message_info(published), SENSOR_QOS, raw=True
    )
    listener.create_subscription(DiagnosticArray, "/diagnostics", statuses, 100)
    with (
        LoopbackModbusServer(ports.transmitter) as transmitter,
        LoopbackModbusServer(ports.plc, registers=102) as plc,
    ):
        transmitter.set_registers(
            0,
            ModbusTcpClient.convert_to_registers(
                [BRIDGE_OUTPUT] * 6, ModbusTcpClient.DATATYPE.FLOAT32
            ),
        )
        plc.set_registers(100, FEED_REGISTERS)
        units = {n: UnitProcess(n, tmp_path, runtime_venv, unit_variables(plant)) for n in NODES}
        try:
            for node, unit in units.items():
                assert unit.notification() == b"READY=1", (node, unit.output())
            ros.spin_until(
                lambda: (
                    all(f"measured_force_n.{g}" in statuses.values(OVERLOAD) for g in gauges)
                    and not stale_subjects(statuses.values(OVERLOAD))
                    and published.frames() >= set(gauges)
                ),
                awaiting="every gauge measured (and heard here), nothing stale",
                timeout_s=30.0,
            )
            until = time.monotonic() + RUN_S
            ros.spin_until(
                lambda: time.monotonic() >= until, awaiting="the run", timeout_s=RUN_S + 10
            )
            assert all(unit.process.poll() is None for unit in units.values())
            units["strain_sensor"].stop(signal.SIGKILL)
            ros.spin_until(
                lambda: (
                    set(gauges) <= stale_subjects(statuses.values(OVERLOAD))
                    and statuses.level("/supervisor: node strain_sensor") == Level.STALE
                ),
                awaiting="the dead node's data STALE",
                timeout_s=STALE_TIMEOUT_S + NODE_TIMEOUT_S + 10.0,
            )
            missing = 1 << HealthBit.MEASUREMENT_STALE | 1 << HealthBit.SUITE_NODE_MISSING
            ros.spin_until(
                lambda: alarm_health(ports.alarms) & missing == missing,
                awaiting="the PLC's health word to say so",
            )
            survivors = [unit for node, unit in units.items() if node != "strain_sensor"]
            assert all(unit.process.poll() is None for unit in survivors)
            statuses_at_exit = {unit.node: unit.stop() for unit in survivors}
        finally:
            for unit in units.values():
                unit.close()
    outputs = {node: unit.output() for node, unit in units.items()}
    assert statuses_at_exit == dict.fromkeys(statuses_at_exit, 0), outputs
    assert not any("Traceback" in output for output in outputs.values()), outputs

    recordings = sorted((tmp_path / "var" / "supervisor" / "recordings").glob("*.mcap"))
    recorded = read_with_rosbags(recordings)
    stamps = every_force_heard_is_recorded(recorded, published, gauges)
    last_force_s = seconds(max(stamp for _, stamp in stamps))
    stale = [
        r.message.header.stamp.sec + r.message.header.stamp.nanosec * 1e-9
        for r in recorded
        if r.topic == "/diagnostics"
        and any(
            s.name == OVERLOAD
            and gauges[0] in stale_subjects({pair.key: pair.value for pair in s.values})
            for s in r.message.status
        )
    ]
    assert min(stale) - last_force_s <= STALE_TIMEOUT_S + DIAGNOSTIC_PERIOD_S + 0.5
    after_the_kill = [
        r for r in recorded if seconds(r.log_time_ns) > last_force_s + STALE_TIMEOUT_S
    ]
    assert {"/model/lateral_force", "/diagnostics"} <= {r.topic for r in after_the_kill}
    reviewed = subprocess.run(
        [str(runtime_venv / "bin" / "review"), *map(str, recordings)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert reviewed.returncode == 0, reviewed.stderr
    assert "stale_measurement" in reviewed.stdout
