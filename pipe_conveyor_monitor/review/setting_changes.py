"""The settings of a recording at each moment: the parameter records written at its start,
then every change after it as ``/parameter_events`` carried it (``ros2 param set``, a tare
setting ``strain_offsets``), at the time the node set them (the event's stamp).

The changes are a topic, not metadata, because ROS publishes them so, with the node's name,
and a topic's messages have times: a metadata record has none.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from types import SimpleNamespace

import yaml

from pipe_conveyor_monitor.core.units import nanoseconds, stamp_ns
from pipe_conveyor_monitor.review.recordings import RecordedMessage, UnreadableMessageError

__all__ = ["PARAMETER_EVENTS", "SettingChange", "changes_of", "recorded_value", "settings_at"]

PARAMETER_EVENTS = "/parameter_events"
MAX_EVENT_DELAY_S = 5.0
"""The longest a parameter event is taken to have been on its way to the recorder."""
_FIELDS = {
    1: "bool_value",
    2: "integer_value",
    3: "double_value",
    4: "string_value",
    5: "byte_array_value",
    6: "bool_array_value",
    7: "integer_array_value",
    8: "double_array_value",
    9: "string_array_value",
}
"""rcl_interfaces/msg/ParameterValue: the field of each type."""


@dataclasses.dataclass(frozen=True)
class SettingChange:
    """A parameter of ``node`` (fully qualified name) set to ``value`` (as ``ros2 param
    get`` shows it) at ``time_ns`` (when the node set it, ns).
    """

    time_ns: int
    node: str
    name: str
    value: str


def _shown(value: object) -> str:
    if isinstance(value, list | tuple) or hasattr(value, "tolist"):
        return repr(list(value))  # type: ignore[call-overload]
    return str(value)


def changes_of(message: RecordedMessage) -> list[SettingChange]:
    """The parameters a recorded ParameterEvent set (new and changed ones).

    Raises:
        UnreadableMessageError: not a ParameterEvent.
    """
    event = message.decoded()
    try:
        parameters: list[SimpleNamespace] = [*event.new_parameters, *event.changed_parameters]
        set_at = _set_at(stamp_ns(int(event.stamp.sec), int(event.stamp.nanosec)), message)
        return [
            SettingChange(
                set_at,
                str(event.node),
                str(p.name),
                _shown(getattr(p.value, _FIELDS[int(p.value.type)])),
            )
            for p in parameters
            if int(p.value.type) in _FIELDS
        ]
    except (AttributeError, TypeError, ValueError):
        raise UnreadableMessageError(f"{message.topic}: not a parameter event") from None


def _set_at(stamp: int, message: RecordedMessage) -> int:
    """When the node set the parameters: the event's stamp (rclpy stamps it as it applies
    them; the recorder receives it later on a busy machine), or the receipt when the stamp
    is none (0) or cannot be (after the receipt, or more than ``MAX_EVENT_DELAY_S`` before).
    """
    receipt = message.log_time_ns
    plausible = 0 < stamp <= receipt and receipt - stamp <= nanoseconds(MAX_EVENT_DELAY_S)
    return stamp if plausible else receipt


def settings_at(
    start: Mapping[str, str], changes: Iterable[SettingChange], node: str, time_ns: int
) -> dict[str, str]:
    """The parameters of ``node`` in force at ``time_ns``: those recorded at the start, then
    every change of that node up to that time.
    """
    values = dict(start)
    for change in changes:
        if change.node == node and change.time_ns <= time_ns:
            values[change.name] = change.value
    return values


def recorded_value(text: str) -> object:
    """A parameter's value as a recording's metadata holds it (YAML text), as the value;
    an empty text is an empty text (YAML would read it as no value).
    """
    if not text:
        return text
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text
