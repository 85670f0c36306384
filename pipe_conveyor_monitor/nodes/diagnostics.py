"""A node's statuses on ``/diagnostics``: the part of ros/diagnostics' diagnostic_updater that
the nodes use (diagnostic_updater is not on PyPI, so it cannot be a dependency here).

Each status is named ``<node's fully qualified name>: <part>`` and carries the node's hardware
id (the conveyor). The reporter publishes every ``period_s`` and, between periods, at once
when the level of any part changes; with ``log_changes`` it also logs each change of a part's
level once, with its message (the cause of a fault reaches the console and journald, not
only /diagnostics).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import setting
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

__all__ = ["DiagnosticsReporter", "DiagnosticsSettings", "Reports"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class DiagnosticsSettings:
    """Every node's: how often it reports (s), and the conveyor its statuses belong to."""

    diagnostic_period: float = setting(
        1.0, "period of the /diagnostics report", "s", 0.01, 60.0, read_only=True
    )
    hardware_id: str = setting(
        "pipe_conveyor", "hardware id of the diagnostics (the conveyor)", read_only=True
    )


Reports = Mapping[str, HealthReport]
"""The node's reports now, by part name, in the order they are published."""


class DiagnosticsReporter:
    """Publishes the reports ``collect()`` returns, periodically and on a change of level."""

    def __init__(
        self,
        node: Node,
        *,
        hardware_id: str,
        period_s: float,
        collect: Callable[[], Reports],
        log_changes: bool = False,
    ) -> None:
        self.hardware_id = hardware_id
        self._node = node
        self._collect = collect
        self._log_changes = log_changes
        self._part_levels: dict[str, Level] = {}
        self._published_levels: tuple[Level, ...] | None = None
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)
        node.create_timer(period_s, self.publish)

    def status(self, part: str, report: HealthReport) -> DiagnosticStatus:
        """The DiagnosticStatus of one part: ``<node's fully qualified name>: <part>``."""
        return DiagnosticStatus(
            level=bytes([int(report.level)]),
            name=f"{self._node.get_fully_qualified_name()}: {part}",
            message=report.message,
            hardware_id=self.hardware_id,
            values=[KeyValue(key=k, value=v) for k, v in report.values.items()],
        )

    def publish(self) -> None:
        """Collect the reports and publish them now."""
        reports = self._collect()
        self._published_levels = tuple(report.level for report in reports.values())
        if self._log_changes:
            self._log(reports)
        array = DiagnosticArray(status=[self.status(p, r) for p, r in reports.items()])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)

    def _log(self, reports: Reports) -> None:
        log = self._node.get_logger()
        for part, report in reports.items():
            if self._part_levels.get(part, Level.OK) == report.level:
                continue
            self._part_levels[part] = report.level
            line = f"{part}: {report.level.name}: {report.message}"
            if report.level is Level.OK:
                log.info(line)
            elif report.level is Level.WARN:
                log.warning(line)
            else:
                log.error(line)

    def publish_if_changed(self, preview: Reports) -> None:
        """Publish now if a level in ``preview`` differs from the last published ones."""
        if tuple(report.level for report in preview.values()) != self._published_levels:
            self.publish()
