"""Decimation to the publish rate: whole-number factors and block-size invariance."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipe_conveyor_monitor.acquisition.decimation import Decimator, decimation_factor
from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError

pytestmark = pytest.mark.unit


def test_10_khz_published_at_100_hz_keeps_every_100th_sample() -> None:
    assert decimation_factor(10_000.0, 100.0) == 100


@pytest.mark.parametrize(("sample", "publish"), [(1000.0, 300.0), (100.0, 200.0), (0.0, 100.0)])
def test_rates_that_do_not_divide_are_refused(sample: float, publish: float) -> None:
    with pytest.raises(ChainSettingsError, match="must"):
        decimation_factor(sample, publish)


@given(
    factor=st.integers(1, 50),
    blocks=st.lists(st.integers(0, 300), min_size=1, max_size=15),
)
def test_decimating_in_blocks_keeps_the_samples_decimating_whole_keeps(
    factor: int, blocks: list[int]
) -> None:
    decimator = Decimator(factor)
    start = 0
    kept: list[int] = []
    for length in blocks:
        kept.extend(start + i for i in range(length)[decimator.rows(length)])
        start += length
    assert kept == list(range(0, sum(blocks), factor))


def test_reset_keeps_the_next_sample() -> None:
    decimator = Decimator(10)
    assert list(range(3)[decimator.rows(3)]) == [0]
    decimator.reset()
    assert list(range(3)[decimator.rows(3)]) == [0]
    assert list(range(20)[decimator.rows(20)]) == [7, 17]
