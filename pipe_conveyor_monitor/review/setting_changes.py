"""The settings of a recording at each moment: the parameter records written at its start,
then every change after it as ``/parameter_events`` carried it (``ros2 param set``, a tare
setting ``strain_offsets``), at the time the recorder received it.

The changes are a topic, not metadata, because ROS publishes them so, with the node's name,
and a topic's messages have times: a metadata record has none.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from types import SimpleNamespace

from pipe_conveyor_monitor.review.recordings import RecordedMessage, UnreadableMessageError

__all__ = ["PARAMETER_EVENTS", "SettingChange", "changes_of", "settings_at"]

PARAMETER_EVENTS = "/parameter_events"
NS_PER_S = 1_000_000_000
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
    get`` shows it) at ``time_ns`` (the recorder's receipt, ns).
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
        return [
            SettingChange(
                message.log_time_ns,
                str(event.node),
                str(p.name),
                _shown(getattr(p.value, _FIELDS[int(p.value.type)])),
            )
            for p in parameters
            if int(p.value.type) in _FIELDS
        ]
    except (AttributeError, TypeError, ValueError):
        raise UnreadableMessageError(f"{message.topic}: not a parameter event") from None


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
