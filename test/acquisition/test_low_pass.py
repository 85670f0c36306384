"""The streaming 20 Hz low-pass: measured response, block-size invariance, non-finite input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from filter_response import measured_gain_db
from hypothesis import given, settings
from hypothesis import strategies as st

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign, StreamingLowPass

pytestmark = pytest.mark.unit

RATE = 1000.0
DESIGN = LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=RATE)


def test_the_cut_off_is_minus_3_db_within_half_a_db() -> None:
    assert measured_gain_db(DESIGN, 20.0) == pytest.approx(-3.01, abs=0.5)


def test_mains_pickup_at_50_hz_is_attenuated_by_more_than_30_db() -> None:
    assert measured_gain_db(DESIGN, 50.0) < -30.0


def test_the_2_hz_idler_ripple_passes_within_a_tenth_of_a_db() -> None:
    assert measured_gain_db(DESIGN, 2.0) == pytest.approx(0.0, abs=0.1)


@settings(max_examples=25, deadline=None)
@given(blocks=st.lists(st.integers(1, 700), min_size=1, max_size=12))
def test_blocks_of_any_size_give_the_output_of_filtering_whole(blocks: list[int]) -> None:
    rng = np.random.default_rng(7)
    signal_in = rng.normal(size=(sum(blocks), 3)).cumsum(axis=0)
    whole = StreamingLowPass(DESIGN, channels=3).process(signal_in)
    streaming = StreamingLowPass(DESIGN, channels=3)
    edges = np.cumsum([0, *blocks])
    pieces = [streaming.process(signal_in[a:b]) for a, b in itertools.pairwise(edges)]
    np.testing.assert_allclose(np.concatenate(pieces), whole, rtol=1e-12, atol=1e-12)


def test_a_constant_signal_passes_unchanged_from_the_first_sample() -> None:
    out = StreamingLowPass(DESIGN, channels=2).process(np.full((50, 2), 1.5e-3))
    np.testing.assert_allclose(out, 1.5e-3, rtol=1e-9)


def test_nan_samples_are_held_at_the_last_value_and_never_reach_the_state() -> None:
    clean = np.full((100, 2), 2.0)
    dirty = clean.copy()
    dirty[40:45, 1] = np.nan
    dirty[70, 1] = np.inf
    lp = StreamingLowPass(DESIGN, channels=2)
    out = lp.process(dirty)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, 2.0, rtol=1e-9)
    assert np.all(np.isfinite(lp.process(clean)))


def test_a_cut_off_at_or_above_nyquist_is_refused_with_the_reason() -> None:
    with pytest.raises(ChainSettingsError, match=r"below the Nyquist frequency of 40 Hz sampling"):
        LowPassDesign(cutoff_hz=20.0, sample_rate_hz=40.0)
