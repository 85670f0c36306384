"""Levels of several parts made one: the roll-up of ros/diagnostics' aggregator, and the
most severe level over a hold.
"""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.levels import Level, held_worst, rolled_up

pytestmark = pytest.mark.unit

OK, WARN, ERROR, STALE = Level.OK, Level.WARN, Level.ERROR, Level.STALE


@pytest.mark.parametrize(
    ("parts", "group"),
    [
        ((), OK),
        ((OK, OK), OK),
        ((OK, WARN), WARN),
        ((WARN, ERROR, OK), ERROR),
        ((STALE,), STALE),
        ((STALE, STALE), STALE),  # all stale: stale
        ((STALE, ERROR), ERROR),  # stale + error: error
        ((STALE, OK), WARN),  # stale + ok: at least warn
        ((STALE, OK, WARN), WARN),
        ((STALE, STALE, ERROR), ERROR),
    ],
)
def test_parts_roll_up_as_the_aggregator_rolls_them(parts: tuple[Level, ...], group: Level) -> None:
    assert rolled_up(parts) is group


@pytest.mark.parametrize(
    ("seen", "held"),
    [
        ((), OK),
        ((OK, WARN, OK), WARN),
        ((OK, STALE, WARN), STALE),
        ((STALE, ERROR, OK), ERROR),  # an error is never held as anything milder
    ],
)
def test_a_hold_keeps_the_most_severe_level_seen(seen: tuple[Level, ...], held: Level) -> None:
    assert held_worst(seen) is held
