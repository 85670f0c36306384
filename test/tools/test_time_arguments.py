"""--start and --end: seconds from the start of the recording, or an ISO time."""

from __future__ import annotations

import datetime

import pytest

from pipe_conveyor_monitor.tools.errors import ToolInputError
from pipe_conveyor_monitor.tools.time_arguments import time_argument

pytestmark = pytest.mark.unit

ORIGIN_NS = 1_797_220_714_000_000_000


def test_seconds_count_from_the_start_of_the_recording() -> None:
    assert time_argument("12.5", ORIGIN_NS) == ORIGIN_NS + 12_500_000_000
    assert time_argument(None, ORIGIN_NS) is None


def test_an_iso_time_is_taken_as_it_says_and_local_without_a_zone() -> None:
    assert time_argument("2026-12-14T03:58:34Z", ORIGIN_NS) == 1_797_220_714_000_000_000
    local = datetime.datetime(2026, 12, 14, 3, 58, 34).astimezone()
    assert time_argument("2026-12-14T03:58:34", ORIGIN_NS) == round(local.timestamp() * 1e9)


def test_anything_else_is_refused_by_name() -> None:
    with pytest.raises(ToolInputError, match="'yesterday' is neither seconds nor an ISO time"):
        time_argument("yesterday", ORIGIN_NS)
