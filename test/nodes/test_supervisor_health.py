"""What the supervisor's summaries say when part of the suite is silent: a stale part never
hides an overload, a short overload stays in the held registers a PLC polls, and a node of
the suite that stops reporting is named.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from loopback import HOST, free_port
from pymodbus.client import ModbusTcpClient
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import HealthBit
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.messages import stamp_from_ns
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros

LEVEL, HELD_LEVEL, HEALTH = 2, 16, 23


class Poller:
    """A PLC reading the header every ``period_s`` on a thread of its own."""

    def __init__(self, port: int, period_s: float) -> None:
        self.timed: list[tuple[float, list[int]]] = []
        """Each read's registers with when it was answered (monotonic s)."""
        self._client = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
        self._period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.wait(self._period_s):
            response = self._client.read_holding_registers(0, count=32, device_id=1)
            if not response.isError():
                self.timed.append((time.monotonic(), list(response.registers)))

    @property
    def reads(self) -> list[list[int]]:
        return [registers for _, registers in self.timed]

    def latest(self) -> list[int]:
        return self.reads[-1] if self.reads else []

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._client.close()


class Belt:
    """The supervisor with its alarm server, fed measured forces; keeps its statuses."""

    def __init__(self, ros: RosHarness, tmp_path: Path, *overrides: Parameter[Any]) -> None:
        self.ros = ros
        self.port = free_port()
        self.node = ros.node("belt")
        self.statuses: list[DiagnosticStatus] = []
        self.node.create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: self.statuses.extend(m.status), STREAM_QOS
        )
        self._forces = self.node.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
        self.supervisor = ros.add(
            SupervisorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("recording.directory", value=str(tmp_path)),
                    Parameter("alarm_server.enabled", value=True),
                    Parameter("alarm_server.port", value=self.port),
                    Parameter("diagnostic_period", value=0.1),
                    *overrides,
                ],
            )
        )
        ros.spin_until(lambda: self._forces.get_subscription_count() > 0, awaiting="the supervisor")
        self.newtons = 20.0
        self.node.create_timer(0.01, self._measure)

    def _measure(self) -> None:
        message = WrenchStamped()
        message.header.stamp = stamp_from_ns(self.node.get_clock().now().nanoseconds)
        message.header.frame_id = "gauge_0"
        message.wrench.force.x = self.newtons
        self._forces.publish(message)

    def status(self, part: str) -> DiagnosticStatus | None:
        named = [s for s in self.statuses if s.name == f"/supervisor: {part}"]
        return named[-1] if named else None

    def level(self, part: str) -> int | None:
        status = self.status(part)
        return None if status is None else status.level[0]


@pytest.fixture
def poller_for() -> Iterator[list[Poller]]:
    pollers: list[Poller] = []
    yield pollers
    for poller in pollers:
        poller.close()


def test_an_overload_with_a_stale_prediction_is_an_error_on_diagnostics_and_registers(
    ros: RosHarness, tmp_path: Path, poller_for: list[Poller]
) -> None:
    """No model runs: the prediction is stale, and a 400 N reading is still an ERROR."""
    belt = Belt(ros, tmp_path, Parameter("stale_timeout", value=0.3))
    plc = Poller(belt.port, 0.05)
    poller_for.append(plc)
    ros.spin_until(
        lambda: belt.level("overload") == Level.WARN and bool(plc.latest()),
        awaiting="the stale prediction among live gauges: a warning",
    )
    belt.newtons = 400.0
    ros.spin_until(lambda: belt.level("overload") == Level.ERROR, awaiting="the overload")
    ros.spin_until(lambda: plc.latest()[LEVEL] == Level.ERROR, awaiting="register 2 at ERROR")
    registers = plc.latest()
    assert registers[HELD_LEVEL] == Level.ERROR
    assert registers[15] == Level.STALE  # level_stale_prediction: staleness on its own
    assert registers[HEALTH] & 1 << HealthBit.PREDICTION_STALE
    overload = belt.status("overload")
    assert overload is not None
    assert {kv.key: kv.value for kv in overload.values}["stale"] == "prediction"


def test_short_spikes_under_a_slow_poll_are_each_seen_on_the_held_register(
    ros: RosHarness, tmp_path: Path, poller_for: list[Poller]
) -> None:
    """Five 0.15 s overloads, 1.5 s apart, read by a PLC polling every 0.5 s with a hold
    of 1 s (twice its poll): after each spike, while it is held, every read says ERROR on
    the held level and OK on the live one.
    """
    belt = Belt(
        ros,
        tmp_path,
        Parameter("stale_timeout", value=60.0),
        Parameter("alarm_server.hold", value=1.0),
    )
    plc = Poller(belt.port, 0.5)
    poller_for.append(plc)
    ros.spin_until(lambda: len(plc.reads) >= 2, awaiting="the PLC polling")
    ends: list[float] = []
    for _ in range(5):
        start = time.monotonic()
        belt.newtons = 400.0
        ros.spin_until(lambda s=start: time.monotonic() - s >= 0.15, awaiting="the spike")  # type: ignore[misc]
        belt.newtons = 20.0
        ends.append(time.monotonic())
        ros.spin_until(lambda s=start: time.monotonic() - s >= 1.5, awaiting="the pause")  # type: ignore[misc]
    for end in ends:
        # from 0.1 s after the spike (its last readings handled) to 0.9 s (inside the hold)
        held = [r for t, r in plc.timed if end + 0.1 <= t <= end + 0.9]
        assert held, "a read in each 0.8 s window of a 0.5 s poll"
        assert all((r[HELD_LEVEL], r[LEVEL]) == (Level.ERROR, Level.OK) for r in held), held


def test_a_node_of_the_suite_that_stops_reporting_is_named_and_flagged(
    ros: RosHarness, tmp_path: Path, poller_for: list[Poller]
) -> None:
    model = ros.add(
        LateralForceModelNode(
            context=ros.context, parameter_overrides=[Parameter("diagnostic_period", value=0.1)]
        )
    )
    belt = Belt(
        ros,
        tmp_path,
        Parameter("node_timeout", value=0.5),
        Parameter("suite_nodes", value=["lateral_force_model"]),
        Parameter("stale_timeout", value=60.0),
    )
    plc = Poller(belt.port, 0.05)
    poller_for.append(plc)
    ros.spin_until(
        lambda: (
            belt.level("node lateral_force_model") == Level.OK
            and bool(plc.latest())
            and not plc.latest()[HEALTH] & 1 << HealthBit.SUITE_NODE_MISSING
        ),
        awaiting="the model heard",
    )
    ros.executor.remove_node(model)  # it stops turning: nothing more on /diagnostics
    ros.spin_until(
        lambda: belt.level("node lateral_force_model") == Level.STALE,
        awaiting="the model missing",
    )
    missing = belt.status("node lateral_force_model")
    assert missing is not None
    assert missing.message.startswith("silent on /diagnostics for ")
    ros.spin_until(
        lambda: bool(plc.latest()[HEALTH] & 1 << HealthBit.SUITE_NODE_MISSING),
        awaiting="the PLC told",
    )
    ros.executor.add_node(model)
    ros.spin_until(
        lambda: belt.level("node lateral_force_model") == Level.OK, awaiting="the model back"
    )
