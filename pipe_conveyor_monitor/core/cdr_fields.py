"""The few fields detection and review read, taken straight from a message's CDR bytes.

Deserializing a whole geometry_msgs/WrenchStamped into Python objects costs more than
everything else the supervisor does with it; detection needs only the stamp, the frame id
and the first value (``wrench.force.x``; ``vector.x`` of a Vector3Stamped; ``data`` of a
std_msgs/Float64). Layout (OMG CDR as ROS 2's rmw write it, little-endian, encapsulation
header ``00 01 00 00``): ``header.stamp.sec`` (int32) and ``.nanosec`` (uint32) at bytes
4 and 8, ``header.frame_id`` as a uint32 length (the terminating NUL included) and its
bytes from 12, then the body (for WrenchStamped six float64, for Vector3Stamped three) at
the next multiple of 8 counted from byte 4, the first float64 its first value. Bytes that do
not fit this layout (another encapsulation, a length past the end, a body cut short, a frame
id that is not UTF-8) raise :class:`CdrLayoutError`; the caller then deserializes them the
full way.
"""

from __future__ import annotations

import dataclasses
import struct

from pipe_conveyor_monitor.core.units import stamp_ns

__all__ = [
    "STAMPED_BODY_BYTES",
    "CdrLayoutError",
    "StatusFields",
    "diagnostic_status",
    "first_float64",
    "stamped_first_float64",
]

CDR_LE = b"\x00\x01"
HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length
FLOAT64 = struct.Struct("<d")
UINT32 = struct.Struct("<I")
ORIGIN = 4  # CDR alignment counts from the end of the encapsulation header
STAMPED_BODY_BYTES = {
    "geometry_msgs/msg/WrenchStamped": 48,  # force and torque, 3 float64 each
    "geometry_msgs/msg/Vector3Stamped": 24,
}
"""The bytes after the header of each stamped type read here."""


class CdrLayoutError(ValueError):
    """Bytes that are not a little-endian CDR message of the expected layout."""


def stamped_first_float64(data: bytes, body_bytes: int = 8) -> tuple[int, str, float]:
    """(stamp in ns, frame id, first float64 after the header) of a ``*Stamped`` message
    whose body of ``body_bytes`` (:data:`STAMPED_BODY_BYTES`) starts with a float64.
    """
    if data[:2] != CDR_LE:
        raise CdrLayoutError(f"encapsulation {data[:4].hex()}, not little-endian CDR")
    try:
        sec, nanosec, length = HEADER.unpack_from(data, ORIGIN)
        end = 16 + length
        if length == 0 or end > len(data) or data[end - 1] != 0:
            raise CdrLayoutError("frame_id runs past the message or lacks its NUL")
        frame_id = data[16 : end - 1].decode("utf-8")
        at = ORIGIN + ((end - ORIGIN + 7) & ~7)
        if at + body_bytes > len(data):
            raise CdrLayoutError(f"the body ends {at + body_bytes - len(data)} bytes short")
        (value,) = FLOAT64.unpack_from(data, at)
    except (struct.error, UnicodeDecodeError) as error:
        raise CdrLayoutError(str(error)) from None
    return stamp_ns(sec, nanosec), frame_id, value


def first_float64(data: bytes) -> float:
    """The float64 a std_msgs/Float64 (or any message that starts with one) holds."""
    if data[:2] != CDR_LE:
        raise CdrLayoutError(f"encapsulation {data[:4].hex()}, not little-endian CDR")
    try:
        (value,) = FLOAT64.unpack_from(data, ORIGIN)
    except struct.error as error:
        raise CdrLayoutError(str(error)) from None
    return float(value)


@dataclasses.dataclass(frozen=True)
class StatusFields:
    """The fields of a diagnostic_msgs/DiagnosticStatus: level, name, message, hardware
    id, and its values as (key, value) pairs in order.
    """

    level: int
    name: str
    message: str
    hardware_id: str
    values: list[tuple[str, str]]


def diagnostic_status(data: bytes) -> StatusFields:
    """A DiagnosticStatus read from its little-endian CDR: ``level`` (a byte at 4), then
    ``name``, ``message`` and ``hardware_id`` (strings: a uint32 length counting the NUL,
    aligned to 4 from byte 4, then the bytes), then ``values`` (a uint32 count, then each
    KeyValue's ``key`` and ``value`` strings). Nothing may follow.
    """
    if data[:2] != CDR_LE or len(data) < 5:
        raise CdrLayoutError(f"encapsulation {data[:4].hex()}, not little-endian CDR")
    at, end = ORIGIN + 1, len(data)
    texts: list[str] = []
    append, unpack = texts.append, UINT32.unpack_from
    try:
        for part in ("names", "values"):
            count = 3
            if part == "values":  # their count, after the three strings
                at = (at + 3) & ~3  # aligned to 4 from ORIGIN, itself a multiple of 4
                (count,) = unpack(data, at)
                at += 4
                if count > end // 8:
                    raise CdrLayoutError(f"{count} values in {end} bytes")
                count *= 2  # a key and a value each
            for _ in range(count):  # the hot loop of a year's overload events
                at = (at + 3) & ~3
                (length,) = unpack(data, at)
                at += 4
                stop = at + length
                if length == 0 or stop > end or data[stop - 1]:
                    raise CdrLayoutError("a string past the message's end or without its NUL")
                append(data[at : stop - 1].decode())
                at = stop
    except (struct.error, UnicodeDecodeError) as error:
        raise CdrLayoutError(str(error)) from None
    if at != end:
        raise CdrLayoutError(f"{end - at} bytes after the last value")
    pairs = texts[3:]
    return StatusFields(
        data[ORIGIN], texts[0], texts[1], texts[2], list(zip(pairs[::2], pairs[1::2], strict=True))
    )
