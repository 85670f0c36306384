"""The ring buffer behind the tare window."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipe_conveyor_monitor.acquisition.recent_rows import RecentRows

pytestmark = pytest.mark.unit


@given(blocks=st.lists(st.integers(0, 30), max_size=10), capacity=st.integers(1, 25))
def test_it_holds_the_last_rows_in_order_whatever_the_block_sizes(
    blocks: list[int], capacity: int
) -> None:
    stream = np.arange(2 * sum(blocks), dtype=np.float64).reshape(-1, 2)
    recent = RecentRows(capacity, channels=2)
    start = 0
    for size in blocks:
        recent.append(stream[start : start + size])
        start += size
    np.testing.assert_array_equal(recent.rows(), stream[max(0, len(stream) - capacity) :])
