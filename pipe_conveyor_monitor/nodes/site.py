"""site node: one view of every conveyor of a site, for its control room.

Finds the conveyors in the graph (each namespace that holds a ``supervisor``; ``conveyors``
names them beforehand), takes every status their nodes publish on ``/diagnostics``, and
keeps one state per conveyor with the aggregator's roll-up: STALE once a conveyor has been
silent for ``stale_after``, except that one last heard in ERROR stays ERROR; and takes each
conveyor's ``supervisor/overload`` events (a restarted site gets the last ones at once).
Publishes on ``/diagnostics`` one status per conveyor (``/site: <conveyor>``, its level and
why, its supervisor's incident counts) and the site's (``/site: site``), on each change and
every ``diagnostic_period``, and logs each change of a conveyor's level. With
``opcua.enabled`` it serves the same state to SCADA over OPC UA (read-only, secured:
:mod:`~pipe_conveyor_monitor.fieldbus.site_opcua`), with its own status ``/site: opcua``;
with ``alarm_server.enabled``, as read-only Modbus registers, a block per conveyor
(:mod:`~pipe_conveyor_monitor.fieldbus.site_registers`), status ``/site: alarm_server``.
Run it at the root namespace, on the site PC (docs/site.md).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.core.topics import OVERLOAD
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.detection.site_state import ConveyorView, SiteSnapshot, SiteState
from pipe_conveyor_monitor.fieldbus.alarm_settings import AlarmParameters, AlarmServerSettingsError
from pipe_conveyor_monitor.fieldbus.opcua_settings import OpcUaSettings, OpcUaSettingsError
from pipe_conveyor_monitor.fieldbus.site_registers import SiteRegisters
from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsSettings, Reports
from pipe_conveyor_monitor.nodes.process import NodeCommand, run_command
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import ParameterError, node_parameters
from pipe_conveyor_monitor.nodes.suite_node import SuiteNode

if TYPE_CHECKING:
    from pipe_conveyor_monitor.fieldbus.alarm_server import AlarmServer
    from pipe_conveyor_monitor.fieldbus.site_opcua import SiteOpcUaServer

__all__ = ["COMMAND", "OpcUaParameters", "SiteNode", "SiteSettings", "main"]

SUPERVISOR = "supervisor"
SITE_PART = "site"
OPCUA_PART = "opcua"
ALARM_PART = "alarm_server"


@dataclasses.dataclass(frozen=True, kw_only=True)
class OpcUaParameters:
    """Whether to serve the site over OPC UA, and how."""

    enabled: bool = setting(False, "serve the site to SCADA over OPC UA", read_only=True)
    server: OpcUaSettings = group(OpcUaSettings)


@dataclasses.dataclass(frozen=True, kw_only=True)
class SiteSettings:
    """Everything the site node is set with."""

    conveyors: tuple[str, ...] = setting(
        (),
        "namespaces of the site's conveyors, watched from the start (empty: those found in "
        "the graph; found ones are added to named ones)",
        read_only=True,
        min_items=0,
    )
    stale_after: float = setting(
        3.0,
        "silence of a conveyor's statuses after which it is STALE (its nodes report every "
        "diagnostic_period)",
        "s",
        0.1,
        3600.0,
        read_only=True,
    )
    discovery_period: float = setting(
        1.0, "period of looking for conveyors in the graph", "s", 0.1, 60.0, read_only=True
    )
    opcua: OpcUaParameters = group(OpcUaParameters, "opcua.")
    alarm_server: AlarmParameters = group(AlarmParameters, "alarm_server.")
    diagnostics: DiagnosticsSettings = group(lambda: DiagnosticsSettings(hardware_id="site"))


PARAMETERS = node_parameters(SiteSettings())


def conveyor_report(view: ConveyorView) -> HealthReport:
    """What the site says of one conveyor."""
    values = {
        "heartbeat": str(view.heartbeat),
        "statuses": str(len(view.statuses)),
        "open_incidents": "none" if view.open_incidents is None else str(view.open_incidents),
        "incidents": "none" if view.incident_count is None else str(view.incident_count),
        "predicted_force_n": "none"
        if view.predicted_force_n is None
        else f"{view.predicted_force_n:.6g}",
        "events": str(view.events),
        "last_event": view.last_event or "none",
    }
    return HealthReport(level=view.level, message=view.message, values=values)


class SiteNode(SuiteNode[SiteSettings]):
    """Thin shell around a :class:`SiteState`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("site", SiteSettings, **kwargs)
        try:
            settings = self.settings()
        except OpcUaSettingsError as error:
            raise ParameterError(self.get_name(), f"opcua.{error}") from None
        except AlarmServerSettingsError as error:
            raise ParameterError(self.get_name(), f"alarm_server.address = {error}") from None
        self._state = SiteState(settings.stale_after, tuple(settings.conveyors))
        self._refused = 0
        self._heartbeat = 0
        self._registers = SiteRegisters(tuple(settings.conveyors), settings.alarm_server.hold)
        self._alarms: AlarmServer | None = None
        if settings.alarm_server.enabled:
            from pipe_conveyor_monitor.fieldbus.alarm_server import (  # noqa: PLC0415 (pymodbus only when served)
                AlarmServer,
            )

            self._alarms = AlarmServer(settings.alarm_server.server, self._table(self._snapshot()))
        self._opcua: SiteOpcUaServer | None = None
        if settings.opcua.enabled:
            from pipe_conveyor_monitor.fieldbus.site_opcua import (  # noqa: PLC0415 (asyncua only when served)
                SiteOpcUaServer,
            )

            try:
                self._opcua = SiteOpcUaServer(settings.opcua.server)
            except OpcUaSettingsError as error:
                raise ParameterError(self.get_name(), f"opcua.{error}") from None
        self._diagnostics = self.diagnostics_reporter(self._reports)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, STREAM_QOS)
        self._subscribed: set[str] = set()
        self.create_timer(settings.discovery_period, self._discover)
        self._discover()

    def views(self) -> list[ConveyorView]:
        """Every conveyor now."""
        return self._state.views(self._now_s())

    def _now_s(self) -> float:
        return seconds(self.get_clock().now().nanoseconds)

    def _discover(self) -> None:
        self._heartbeat += 1
        for name, namespace in self.get_node_names_and_namespaces():
            if name == SUPERVISOR and namespace != "/":
                self._state.expect(namespace)
        for view in self._state.views(self._now_s()):
            if view.name not in self._subscribed:
                self._subscribed.add(view.name)
                self.create_subscription(
                    DiagnosticStatus,
                    f"{view.name}/{OVERLOAD.name}",
                    lambda event, conveyor=view.name: self._on_event(conveyor, event),
                    EVENT_QOS,
                )
        self._refresh()

    def _on_event(self, conveyor: str, event: DiagnosticStatus) -> None:
        self._state.take_event(conveyor, str(event.message))
        self._refresh()

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        now = self._now_s()
        taken = False
        for status in message.status:
            byte = status.level[0] if isinstance(status.level, bytes) else status.level
            try:
                level = Level(byte)
            except ValueError:
                self._refused += 1
                self.get_logger().warning(
                    f"refused a status of level {byte!r}, no DiagnosticStatus level "
                    f"({status.name!r}; {self._refused} so far)",
                    throttle_duration_sec=5.0,
                )
                continue
            report = HealthReport(
                level=level,
                message=str(status.message),
                values={str(kv.key): str(kv.value) for kv in status.values},
            )
            taken |= self._state.take(str(status.name), report, now)
        if taken:
            self._refresh()

    def _refresh(self) -> None:
        """Show the state now: to OPC UA (each change, in order), to the registers and on
        ``/diagnostics`` (when a report changed); log the servers' notices.
        """
        snapshot = self._snapshot()
        for server in (self._opcua, self._alarms):
            for notice in server.take_notices() if server is not None else []:
                self.get_logger().warning(notice)
        if self._opcua is not None:
            self._opcua.publish(snapshot)
        if self._alarms is not None:
            self._alarms.publish(self._table(snapshot))
        self._diagnostics.publish_if_changed(self._reports())

    def _snapshot(self) -> SiteSnapshot:
        now = self._now_s()
        views = self._state.views(now)
        site = self._site_report(views, now)
        return SiteSnapshot(site.level, site.message, views)

    def _table(self, snapshot: SiteSnapshot) -> list[int]:
        """The site registers now (msg_schemas/site_registers.yaml)."""
        return self._registers.table(snapshot, self._heartbeat, self._now_s())

    def _site_report(self, views: list[ConveyorView], now: float) -> HealthReport:
        counts = {lvl.name: sum(1 for v in views if v.level is lvl) for lvl in Level}
        shown = ", ".join(f"{n} {name}" for name, n in counts.items() if n)
        return HealthReport(
            level=self._state.site_level(now),
            message=f"{len(views)} conveyors: {shown}" if views else "no conveyor found yet",
            values={"conveyors": str(len(views)), "refused_statuses": str(self._refused)},
        )

    def _reports(self) -> Reports:
        now = self._now_s()
        views = self._state.views(now)
        reports = {SITE_PART: self._site_report(views, now)}
        if self._opcua is not None:
            reports[OPCUA_PART] = self._opcua.report()
        if self._alarms is not None:
            reports[ALARM_PART] = self._alarms.report(self._registers.slots())
        return reports | {view.name: conveyor_report(view) for view in views}

    def destroy_node(self) -> None:
        """Stop the servers with the node (first: a stopping site shows nothing)."""
        for server in (getattr(self, "_opcua", None), getattr(self, "_alarms", None)):
            if server is not None:
                server.close()
        super().destroy_node()


COMMAND = NodeCommand("site", SiteNode, PARAMETERS, __doc__.split("\n\n")[0])


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until SIGINT or SIGTERM (exit 0; 2 if it cannot start)."""
    raise SystemExit(run_command(COMMAND, args))


if __name__ == "__main__":
    main()
