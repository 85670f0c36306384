"""The suite's signals in a recording, decoded, in log-time order: measured force and strain
per gauge, predicted force and a measurement's interval about it (at their stamps), fill
ratio, particle size and mass flow (at their receipt: Float64 carries no stamp), belt speed
when it was published, the overload events, the gauges' saturation reports, and a station's
overlap offset from its pattern.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections.abc import Iterator

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.review.recordings import (
    RecordedMessage,
    Recordings,
    UnreadableMessageError,
)
from pipe_conveyor_monitor.review.setting_changes import PARAMETER_EVENTS, changes_of
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics

__all__ = ["Sample", "Signal", "samples"]


class Signal(enum.Enum):
    """What a sample is."""

    MEASURED = "measured"
    STRAIN = "strain"
    PREDICTED = "predicted"
    PREDICTION_INTERVAL = "prediction_interval"
    FILL_RATIO = "fill_ratio"
    PARTICLE_SIZE = "particle_size"
    MASS_FLOW = "mass_flow"
    BELT_SPEED = "belt_speed"
    SATURATION = "saturation"
    EVENT = "event"
    SETTING = "setting"
    OVERLAP_OFFSET = "overlap_offset"
    STATION_PATTERN = "station_pattern"


@dataclasses.dataclass(frozen=True)
class Sample:
    """One value: its signal, the gauge (measured, strain, saturation), its time and its
    receipt (s), the value (N, 1, m, kg/s, m/s, rad; 1.0 / 0.0 for saturation; a
    measurement's interval's half-width about the prediction of its stamp; a station's
    overlap offset with the station as the gauge; a station's pattern as the supervisor
    published it, with the station as the gauge and its status's values as JSON in the
    text); an event's text, rule and
    state (opened, cleared, ended), with its subject as the gauge; a setting's node as the
    gauge, its parameter as the rule, its new value as the text.
    """

    signal: Signal
    gauge: str
    time_s: float
    received_s: float
    value: float
    text: str = ""
    rule: str = ""
    state: str = ""


def samples(
    recordings: Recordings,
    suite: SuiteTopics,
    *,
    start_ns: int | None = None,
    end_ns: int | None = None,
) -> Iterator[Sample]:
    """Every sample of the suite's signals in the files, in log-time order."""
    floats = {
        suite.fill_ratio: Signal.FILL_RATIO,
        suite.particle_size: Signal.PARTICLE_SIZE,
        suite.mass_flow: Signal.MASS_FLOW,
        suite.belt_speed: Signal.BELT_SPEED,
    }
    gauge_status = f"{suite.namespace}/strain_sensor: gauge "
    for message in recordings.messages(start_ns=start_ns, end_ns=end_ns):
        try:
            yield from _samples_of(message, suite, floats, gauge_status)
        except UnreadableMessageError as error:
            recordings.skip_unreadable(message, error)


def _samples_of(  # noqa: PLR0911 (one return per kind of topic)
    message: RecordedMessage, suite: SuiteTopics, floats: dict[str, Signal], gauge_status: str
) -> list[Sample]:
    """The samples one message holds (none for a topic of no signal).

    Raises:
        UnreadableMessageError: its bytes are not of its type.
    """
    received = message.log_time_ns / NS_PER_S
    topic = message.topic
    if topic in (suite.measured, suite.predicted, suite.strain):
        stamp_ns, frame_id, value = message.stamped_value()
        signal = {suite.measured: Signal.MEASURED, suite.predicted: Signal.PREDICTED}.get(
            topic, Signal.STRAIN
        )
        sec, nanosec = divmod(stamp_ns, NS_PER_S)  # s as the header gives them
        return [Sample(signal, frame_id, sec + nanosec / NS_PER_S, received, value)]
    if topic == suite.prediction_interval:
        return [_interval(message, received)]
    if topic in floats:
        return [Sample(floats[topic], "", received, received, message.float_value())]
    if topic == suite.overload:
        status = message.status_fields()
        values = dict(status.values)
        return [
            Sample(
                Signal.EVENT,
                values.get("subject", ""),
                received,
                received,
                0.0,
                status.message,
                values.get("rule", ""),
                values.get("state", ""),
            )
        ]
    if topic == suite.station_pattern:
        return _station_pattern(message, received)
    if topic == PARAMETER_EVENTS:
        return [
            Sample(Signal.SETTING, c.node, received, received, 0.0, c.value, c.name)
            for c in changes_of(message)
        ]
    if topic == "/diagnostics":
        found = []
        try:
            for status in message.decoded().status:
                if status.name.startswith(gauge_status):
                    values = {kv.key: kv.value for kv in status.values}
                    saturated = values.get("saturated_samples", "0") not in ("", "0")
                    gauge = status.name[len(gauge_status) :]
                    found.append(
                        Sample(Signal.SATURATION, gauge, received, received, float(saturated))
                    )
        except AttributeError:
            raise UnreadableMessageError(f"{topic}: not a diagnostic array") from None
        return found
    return []


def _interval(message: RecordedMessage, received: float) -> Sample:
    """A measurement's interval about a prediction: its half-width (force.y, N) at the
    prediction's stamp.

    Raises:
        UnreadableMessageError: not a WrenchStamped.
    """
    try:
        decoded = message.decoded()
        stamp = decoded.header.stamp
        time_s = stamp.sec + stamp.nanosec / NS_PER_S
        half_width = float(decoded.wrench.force.y)
    except (AttributeError, TypeError, ValueError):
        raise UnreadableMessageError(f"{message.topic}: not a WrenchStamped") from None
    return Sample(
        Signal.PREDICTION_INTERVAL, str(decoded.header.frame_id), time_s, received, half_width
    )


STATION_PART = ": station "


def _station_pattern(message: RecordedMessage, received: float) -> list[Sample]:
    """A station's pattern as published, and its overlap offset (rad) where a roller stood
    out.
    """
    status = message.status_fields()
    values = dict(status.values)
    station = status.name.partition(STATION_PART)[2]
    published = Sample(
        Signal.STATION_PATTERN, station, received, received, math.nan, json.dumps(values)
    )
    try:
        offset = float(values.get("overlap_offset_rad", "none"))
    except ValueError:
        return [published]
    return [published, Sample(Signal.OVERLAP_OFFSET, station, received, received, offset)]
