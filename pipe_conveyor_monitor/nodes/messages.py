"""Small helpers on ROS messages that every node (and the tests) share."""

from __future__ import annotations

import importlib
from typing import Any, TypeVar

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.cdr_fields import (
    STAMPED_BODY_BYTES,
    CdrLayoutError,
    first_float64,
    stamped_first_float64,
)
from pipe_conveyor_monitor.core.units import NS_PER_S

__all__ = [
    "MalformedMessageError",
    "decoded",
    "float64_of",
    "message_class",
    "stamp_from_ns",
    "stamp_ns",
    "stamped_value",
]

M = TypeVar("M")
TYPE_NAMES = {
    WrenchStamped: "geometry_msgs/msg/WrenchStamped",
    Vector3Stamped: "geometry_msgs/msg/Vector3Stamped",
}


class MalformedMessageError(ValueError):
    """Bytes that are no message of the expected type (truncated, a length past the end, the
    wrong layout); the message says what the decoder found.
    """


def stamp_ns(message: Any) -> int:  # noqa: ANN401 (any message with a std_msgs/Header)
    """A message's header stamp in ns."""
    return int(message.header.stamp.sec) * NS_PER_S + int(message.header.stamp.nanosec)


def stamp_from_ns(nanoseconds: int) -> TimeMsg:
    """A builtin_interfaces/Time of ``nanoseconds`` (>= 0) since the epoch."""
    sec, nanosec = divmod(nanoseconds, NS_PER_S)
    return TimeMsg(sec=sec, nanosec=nanosec)


def message_class(type_name: str) -> type[Any]:
    """The Python class of ``package/msg/Name``."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]


def decoded(data: bytes, kind: type[M]) -> M:
    """The message of type ``kind`` that ``data`` serializes.

    Raises:
        MalformedMessageError: bytes that are no such message.
    """
    try:
        return deserialize_message(data, kind)
    except (RuntimeError, UnicodeDecodeError) as error:  # rclpy's RMWError is a RuntimeError
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise MalformedMessageError(
            f"{len(data)} bytes are no {kind.__name__}: {reason.split(', at ')[0]}"
        ) from None


def stamped_value(
    data: bytes, kind: type[WrenchStamped | Vector3Stamped]
) -> tuple[int, str, float]:
    """(stamp in ns, frame id, ``wrench.force.x`` or ``vector.x``) of a serialized
    WrenchStamped or Vector3Stamped: read from the bytes, or, in an encoding that reading
    does not know, deserialized.

    Raises:
        MalformedMessageError: bytes that are no such message.
    """
    try:
        return stamped_first_float64(data, STAMPED_BODY_BYTES[TYPE_NAMES[kind]])
    except CdrLayoutError:
        message = decoded(data, kind)
        value = message.wrench.force.x if kind is WrenchStamped else message.vector.x
        return stamp_ns(message), str(message.header.frame_id), float(value)


def float64_of(data: bytes) -> float:
    """The value of a serialized std_msgs/Float64 (read from the bytes, or deserialized).

    Raises:
        MalformedMessageError: bytes that are no std_msgs/Float64.
    """
    try:
        return first_float64(data)
    except CdrLayoutError:
        return float(decoded(data, Float64).data)
