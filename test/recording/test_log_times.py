"""Log times follow the order in which a topic's messages were delivered."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.recording.log_times import CLOCK_SET_BACK_NS, LogTimes

pytestmark = pytest.mark.unit


def test_in_order_receive_stamps_are_the_log_times() -> None:
    log_times = LogTimes()
    assert [log_times.stamp("/t", ns) for ns in (10, 20, 30)] == [10, 20, 30]


def test_a_message_re_sent_to_fill_a_gap_does_not_move_the_ones_after_it_earlier() -> None:
    log_times = LogTimes()
    # note 0 of a latched history re-sent, stamped 70 ms after notes 1 and 2, delivered first
    stamps = [log_times.stamp("/notes", ns) for ns in (1_070_000_000, 1_000_000_001, 1_000_000_002)]
    assert stamps == [1_070_000_000, 1_070_000_000, 1_070_000_000]
    assert log_times.stamp("/notes", 1_080_000_000) == 1_080_000_000


def test_topics_are_independent() -> None:
    log_times = LogTimes()
    assert log_times.stamp("/a", 500) == 500
    assert log_times.stamp("/b", 100) == 100


def test_a_clock_set_back_is_followed_not_pinned() -> None:
    log_times = LogTimes()
    hour = 3_600_000_000_000
    assert log_times.stamp("/t", 2 * hour) == 2 * hour
    assert log_times.stamp("/t", hour) == hour  # set back an hour: the stamps go on from there
    assert log_times.stamp("/t", hour + 1) == hour + 1
    assert log_times.stamp("/t", hour + 1 - CLOCK_SET_BACK_NS // 2) == hour + 1  # held back
