"""plant_feed node: the plant's feed on the suite's feed topics.

Publishes (relative names, std_msgs/Float64, SI units) ``feed/particle_size`` (m),
``feed/mass_flow`` (kg/s) and ``belt/speed`` (m/s), each from its own source: a fixed value
(``<quantity>.source: parameter``, e.g. the crusher's closed-side setting) every ``period``,
or a PLC register polled read-only over Modbus TCP every ``period`` (``modbus``: a belt
scale in t/h, the drive's speed), or not at all (``none``). Every node that needs the feed
(lateral_force_model, supervisor, the recording) takes it from those topics, so one node
owns the plant's feed instruments. Reports where each value comes from and the PLC's state
on ``/diagnostics``; a dead PLC is ERROR with the reason, and nothing is published for its
quantities until it answers again. See msg_schemas/topics.yaml.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from std_msgs.msg import Float64

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.sources.plant_feed import (
    UNITS,
    FeedChannel,
    FeedOrigin,
    FeedQuantity,
    PlantFeed,
    PlantFeedSettings,
)
from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.detection.activity import Activity
from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsSettings, Reports
from pipe_conveyor_monitor.nodes.modbus_parameters import ModbusClientParameters
from pipe_conveyor_monitor.nodes.process import NodeCommand, run_command
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import ParameterError, node_parameters
from pipe_conveyor_monitor.nodes.suite_node import SuiteNode

__all__ = ["COMMAND", "PLANT_FEED_PARAMETERS", "PlantFeedNode", "main"]

STATUS_PART = "feed"
DROP_HOLD_S = 10.0
"""How long the status stays WARN after a non-finite reading was dropped."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class FeedChannelParameters:
    """Where one quantity comes from: a fixed value (SI), or a register, its scale and unit."""

    source: FeedOrigin = setting(FeedOrigin.NONE, "where {quantity} comes from", read_only=True)
    value: float = setting(
        0.0, "the fixed {quantity} (source parameter)", "{si}", 0.0, 1.0e6, read_only=True
    )
    address: int = setting(
        0, "register of {quantity} (source modbus, 0-based)", "1", 0, 65535, read_only=True
    )
    scale: float = setting(
        1.0, "{quantity}.unit per raw count (source modbus)", "{quantity}.unit", read_only=True
    )
    unit: str = setting(
        "", "unit of the scaled register (source modbus)", choices=("{units}",), read_only=True
    )

    def channel(self, quantity: FeedQuantity) -> FeedChannel:
        """The channel of ``quantity``.

        Raises:
            SourceConfigError: a fixed value not above 0, a unit or scale it cannot have.
        """
        return FeedChannel(
            quantity=quantity,
            origin=self.source,
            value=self.value,
            address=self.address,
            scale=self.scale,
            unit=self.unit,
        )


def channel_group(quantity: FeedQuantity) -> Any:  # noqa: ANN401 (a dataclass field)
    """The group of ``quantity``'s parameters, ``<quantity>.*``, its unit SI by default."""
    return group(
        lambda: FeedChannelParameters(unit=quantity.unit),
        f"{quantity.value}.",
        quantity=quantity.value,
        si=quantity.unit,
        units="|".join(UNITS[quantity]),
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlantFeedNodeSettings:
    """Everything the plant_feed node is set with."""

    period: float = setting(
        0.1, "period of the fixed values and of the PLC polls", "s", 0.01, 60.0, read_only=True
    )
    particle_size: FeedChannelParameters = channel_group(FeedQuantity.PARTICLE_SIZE)
    mass_flow: FeedChannelParameters = channel_group(FeedQuantity.MASS_FLOW)
    belt_speed: FeedChannelParameters = channel_group(FeedQuantity.BELT_SPEED)
    modbus: ModbusClientParameters = group(ModbusClientParameters, "modbus.")
    diagnostics: DiagnosticsSettings = group(DiagnosticsSettings)

    def plant_feed_settings(self) -> PlantFeedSettings:
        """The plant feed's settings.

        Raises:
            SourceConfigError: a channel that cannot be read, or nothing to publish.
        """
        return PlantFeedSettings(
            channels=tuple(getattr(self, q.value).channel(q) for q in FeedQuantity),
            connection=self.modbus.connection,
            register_type=self.modbus.register_type,
            data_type=self.modbus.data_type,
            period_s=self.period,
        )


PLANT_FEED_PARAMETERS = node_parameters(PlantFeedNodeSettings())


class PlantFeedNode(SuiteNode[PlantFeedNodeSettings]):
    """Thin shell around a :class:`PlantFeed`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("plant_feed", PlantFeedNodeSettings, **kwargs)
        self._feed: PlantFeed | None = None
        try:
            self._settings = self.settings().plant_feed_settings()
        except SourceConfigError as error:
            raise ParameterError(self.get_name(), str(error)) from None
        self._feed = PlantFeed(self._settings, lambda: self.get_clock().now().nanoseconds)
        self._latest: dict[FeedQuantity, float] = {}
        self._dropped = dict.fromkeys(FeedQuantity, 0)
        self._activity = Activity()
        self._last_drop_s: dict[FeedQuantity, float] = {}
        self._outputs = {
            c.quantity: self.create_publisher(Float64, c.quantity.topic, STREAM_QOS)
            for c in self._settings.channels
            if c.origin is not FeedOrigin.NONE
        }
        self._diagnostics = self.diagnostics_reporter(self._reports)
        self.create_timer(self._settings.period_s, self._publish)

    def _publish(self) -> None:
        assert self._feed is not None
        now_ns = self.get_clock().now().nanoseconds
        readings = self._feed.read(now_ns)
        for reading in readings:
            self._outputs[reading.quantity].publish(Float64(data=reading.value))
            self._latest[reading.quantity] = reading.value
        if readings:
            self._activity.took(seconds(max(r.stamp_ns for r in readings)))
            self._activity.gave(seconds(now_ns))
        for quantity, count in self._feed.dropped.items():
            if count > self._dropped[quantity]:
                self._dropped[quantity] = count
                self._last_drop_s[quantity] = seconds(now_ns)
        self._diagnostics.publish_if_changed(self._reports())

    def _reports(self) -> Reports:
        assert self._feed is not None
        status = self._feed.status()
        now_s = seconds(self.get_clock().now().nanoseconds)
        values: dict[str, str] = {"source": status.message} | self._activity.values(now_s)
        dropped = []
        for channel in self._settings.channels:
            name = channel.quantity.value
            values[name] = self._settings.describe(channel)
            latest = self._latest.get(channel.quantity)
            values[f"{name}.latest"] = "none" if latest is None else f"{latest:.6g}"
            values[f"{name}.dropped"] = str(self._dropped[channel.quantity])
            last = self._last_drop_s.get(channel.quantity)
            if last is not None and now_s - last < DROP_HOLD_S:
                reason = self._feed.last_dropped.get(channel.quantity, f"{name} readings")
                dropped.append(f"{reason} dropped (not published)")
        if not status.up:
            report = HealthReport(
                level=Level.ERROR, message=f"source down: {status.message}", values=values
            )
        elif dropped:
            report = HealthReport(level=Level.WARN, message="; ".join(dropped), values=values)
        else:
            report = HealthReport(level=Level.OK, message="publishing", values=values)
        return {STATUS_PART: report}

    def destroy_node(self) -> None:
        """Stop polling the PLC with the node, also one whose construction failed."""
        feed = getattr(self, "_feed", None)
        if feed is not None:
            feed.close()
        super().destroy_node()


COMMAND = NodeCommand("plant_feed", PlantFeedNode, PLANT_FEED_PARAMETERS, __doc__.split("\n\n")[0])


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until SIGINT or SIGTERM (exit 0; 2 if it cannot start)."""
    raise SystemExit(run_command(COMMAND, args))


if __name__ == "__main__":
    main()
