"""Small helpers on ROS messages that every node (and the tests) share."""

from __future__ import annotations

import importlib
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg

__all__ = ["NS_PER_S", "message_class", "stamp_from_ns", "stamp_ns"]

NS_PER_S = 1_000_000_000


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
