"""The fields read straight from the CDR bytes are the fields rclpy deserializes."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.cdr_fields import (
    STAMPED_BODY_BYTES,
    CdrLayoutError,
    first_float64,
    stamped_first_float64,
)
from pipe_conveyor_monitor.core.units import stamp_ns
from pipe_conveyor_monitor.nodes.messages import float64_of, stamped_value

pytestmark = pytest.mark.unit

FRAME_IDS = st.text(
    st.characters(exclude_categories=["Cs"], exclude_characters="\x00"), max_size=40
)
VALUES = st.floats(allow_nan=True, allow_infinity=True)


def same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@given(
    frame_id=FRAME_IDS,
    sec=st.integers(-(2**31), 2**31 - 1),
    nanosec=st.integers(0, 999_999_999),
    value=VALUES,
    kind=st.sampled_from([WrenchStamped, Vector3Stamped]),
)
def test_stamp_frame_and_first_value_match_rclpys_deserialization(
    frame_id: str, sec: int, nanosec: int, value: float, kind: type
) -> None:
    message = kind()
    message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
    message.header.frame_id = frame_id
    if kind is WrenchStamped:
        message.wrench.force.x, message.wrench.force.y = value, 7.0
    else:
        message.vector.x, message.vector.y = value, 7.0
    stamp, frame, first = stamped_first_float64(serialize_message(message))
    assert (stamp, frame) == (stamp_ns(sec, nanosec), frame_id)
    assert same(first, value)


@given(value=VALUES)
def test_a_float64_is_its_first_eight_bytes_after_the_header(value: float) -> None:
    assert same(first_float64(serialize_message(Float64(data=value))), value)


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\x00\x00\x00\x00" + bytes(40),  # big-endian CDR: not this reader's
        serialize_message(WrenchStamped())[:14],  # cut inside the frame id's length
        b"\x00\x01\x00\x00" + bytes(8) + (200).to_bytes(4, "little") + b"gauge\x00",  # past the end
        b"\x00\x01\x00\x00" + bytes(8) + (3).to_bytes(4, "little") + b"\xff\xfe\x00" + bytes(16),
    ],
)
def test_bytes_of_another_layout_are_refused_by_name(data: bytes) -> None:
    with pytest.raises(CdrLayoutError):
        stamped_first_float64(data)


def test_bytes_it_cannot_read_are_deserialized_instead() -> None:
    message = WrenchStamped()
    message.header.frame_id, message.wrench.force.x = "gauge_3", 41.5
    data = bytearray(serialize_message(message))
    data[1] = 0x03  # an encapsulation id the fast path does not know (PL_CDR_LE, same body)
    assert stamped_value(bytes(data), WrenchStamped) == (0, "gauge_3", 41.5)
    float_data = bytearray(serialize_message(Float64(data=2.5)))
    float_data[1] = 0x03
    assert float64_of(bytes(float_data)) == 2.5


def test_a_body_cut_short_is_refused_even_where_its_first_value_is_whole() -> None:
    data = serialize_message(WrenchStamped())
    body = STAMPED_BODY_BYTES["geometry_msgs/msg/WrenchStamped"]
    assert stamped_first_float64(data, body)[2] == 0.0
    with pytest.raises(CdrLayoutError, match="the body ends 8 bytes short"):
        stamped_first_float64(data[:-8], body)
