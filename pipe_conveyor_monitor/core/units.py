"""Time in the suite's two units: integer nanoseconds (ROS stamps, MCAP log times, the
clocks) and float seconds (detection, the physics, what people read). REP 103: SI units on
every topic and parameter; these are the only conversions between the two.
"""

from __future__ import annotations

__all__ = ["NS_PER_S", "nanoseconds", "seconds", "split_stamp", "stamp_ns"]

NS_PER_S = 1_000_000_000


def seconds(nanoseconds: int) -> float:
    """``nanoseconds`` (ns) in s."""
    return nanoseconds / NS_PER_S


def nanoseconds(seconds: float) -> int:
    """``seconds`` (s) in whole ns, rounded to the nearest."""
    return round(seconds * NS_PER_S)


def stamp_ns(sec: int, nanosec: int) -> int:
    """A builtin_interfaces/Time's (``sec``, ``nanosec``) in ns since the epoch."""
    return sec * NS_PER_S + nanosec


def split_stamp(nanoseconds: int) -> tuple[int, int]:
    """``nanoseconds`` as a builtin_interfaces/Time's (``sec``, ``nanosec``)."""
    return divmod(nanoseconds, NS_PER_S)
