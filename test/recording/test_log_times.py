"""Log times follow the order in which a topic's messages were delivered."""

from __future__ import annotations

from pipe_conveyor_monitor.recording.log_times import LogTimes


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
