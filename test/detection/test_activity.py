"""A node's last input and output, as its statuses say them."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.detection.activity import Activity

pytestmark = pytest.mark.unit


def test_it_says_never_until_something_came_then_how_long_ago() -> None:
    activity = Activity()
    assert activity.values(10.0) == {"last_input_s_ago": "never", "last_output_s_ago": "never"}
    activity.took(10.0)
    activity.gave(10.5)
    assert activity.values(12.0) == {"last_input_s_ago": "2.000", "last_output_s_ago": "1.500"}
    assert activity.values(9.0)["last_input_s_ago"] == "0.000"  # a clock set back: not negative
