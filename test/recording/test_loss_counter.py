"""Counting what was lost before the recorder took it, from the publishers' numbers."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.recording.loss_counter import LossCounter, TopicLosses

pytestmark = pytest.mark.unit

A, B = b"publisher-a", b"publisher-b"


def test_gaps_in_each_publishers_numbers_are_missed_messages() -> None:
    counter = LossCounter()
    for sequence in (1, 2, 3, 7, 8, 10):  # 4, 5, 6 and 9 never arrived
        counter.taken("/t", A, sequence)
    for sequence in (100, 101, 102):  # a second publisher, complete
        counter.taken("/t", B, sequence)
    assert counter.totals() == {"/t": TopicLosses(taken=9, missed=4, reported_lost=0)}


def test_late_messages_fill_the_gap_they_left() -> None:
    counter = LossCounter()
    for sequence in (12, 13, 14, 5, 6, 7, 8, 9, 10, 11, 15):  # re-sent after discovery
        counter.taken("/t", A, sequence)
    assert counter.totals()["/t"].missed == 0


def test_without_numbers_only_what_the_middleware_reports_counts() -> None:
    counter = LossCounter()
    counter.taken("/t", A, None)
    counter.taken("/t", A, None)
    counter.reported_lost("/t", 3)
    assert counter.totals() == {"/t": TopicLosses(taken=2, missed=0, reported_lost=3)}
