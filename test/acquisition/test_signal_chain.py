"""The signal chain: bridge readings to filtered, decimated strain and force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings, SignalChain

pytestmark = pytest.mark.unit

RATE = 1000.0
PERIOD_NS = 1_000_000
SETTINGS = ChainSettings(
    low_pass=LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=RATE),
    publish_rate_hz=100.0,
    full_scale_ratio=2.0e-3,
    gap_timeout_s=0.1,
)
CALIBRATION = ForceCalibration(gains=(1.0e5, 1.0e5), offsets=(1.0e-4, 0.0))


def block(ratio: np.ndarray, start_ns: int = 0) -> SampleBlock:
    rows = np.asarray(ratio, dtype=np.float64).reshape(-1, 2)
    return SampleBlock(start_ns + PERIOD_NS * np.arange(rows.shape[0], dtype=np.int64), rows)


def steady(strain: float, rows: int, start_ns: int = 0) -> SampleBlock:
    """Both gauges at one strain for ``rows`` samples."""
    return block(np.tile(QuarterBridge().ratio(np.array([strain, strain])), (rows, 1)), start_ns)


def chain() -> SignalChain:
    return SignalChain(SETTINGS, CALIBRATION, channels=2)


def test_a_steady_bridge_gives_the_calibrated_force_at_the_publish_rate() -> None:
    strain = np.array([4.0e-4, 3.0e-4])
    ratio = QuarterBridge().ratio(strain)
    out = chain().process(block(np.tile(ratio, (1000, 1))))
    assert len(out) == 100
    np.testing.assert_array_equal(out.times_ns, 10 * PERIOD_NS * np.arange(100))
    np.testing.assert_allclose(out.strain, np.tile(strain, (100, 1)), rtol=1e-9)
    np.testing.assert_allclose(out.force, np.tile([30.0, 30.0], (100, 1)), rtol=1e-6)
    assert out.valid.all()


@settings(max_examples=25, deadline=None)
@given(sizes=st.lists(st.integers(0, 400), min_size=1, max_size=10))
def test_blocks_of_any_size_give_the_output_of_one_block(sizes: list[int]) -> None:
    rng = np.random.default_rng(11)
    ratio = rng.normal(0.0, 1.0e-4, size=(sum(sizes), 2))
    whole = chain().process(block(ratio))
    streaming = chain()
    edges = np.cumsum([0, *sizes])
    pieces = [
        streaming.process(block(ratio[a:b], start_ns=int(a) * PERIOD_NS))
        for a, b in itertools.pairwise(edges)
    ]
    np.testing.assert_array_equal(np.concatenate([p.times_ns for p in pieces]), whole.times_ns)
    np.testing.assert_allclose(np.vstack([p.force for p in pieces]), whole.force, rtol=1e-12)
    assert streaming.counters.filter_restarts == 0


def test_a_gap_longer_than_the_timeout_restarts_the_filter_at_the_new_level() -> None:
    signal_chain = chain()
    signal_chain.process(steady(1.0e-4, rows=500))
    after_gap = signal_chain.process(steady(5.0e-4, rows=200, start_ns=700 * PERIOD_NS))
    assert signal_chain.counters.filter_restarts == 1
    # restarted in steady state at the new level: no step response smeared over the gap
    np.testing.assert_allclose(after_gap.strain, 5.0e-4, rtol=1e-9)
    assert after_gap.times_ns[0] == 700 * PERIOD_NS


def test_a_gap_within_the_timeout_is_filtered_through() -> None:
    signal_chain = chain()
    signal_chain.process(steady(1.0e-4, rows=500))
    after = signal_chain.process(steady(5.0e-4, rows=200, start_ns=550 * PERIOD_NS))
    assert signal_chain.counters.filter_restarts == 0
    assert after.strain[0, 0] < 2.0e-4  # the step response of the filter, not a restart


def test_time_running_backwards_restarts_the_filter() -> None:
    signal_chain = chain()
    signal_chain.process(block(np.zeros((100, 2)), start_ns=10**9))
    signal_chain.process(block(np.zeros((100, 2))))
    assert signal_chain.counters.filter_restarts == 1


def test_non_finite_samples_are_counted_per_gauge_and_their_outputs_are_not_valid() -> None:
    ratio = np.tile(QuarterBridge().ratio(np.array([3.0e-4, 3.0e-4])), (100, 1))
    ratio[20:40, 1] = np.nan
    ratio[50, 1] = np.inf
    signal_chain = chain()
    out = signal_chain.process(block(ratio))
    assert signal_chain.counters.non_finite.tolist() == [0, 21]
    assert np.isfinite(out.force).all()
    assert out.valid[:, 0].all()
    assert np.flatnonzero(~out.valid[:, 1]).tolist() == [2, 3, 5]  # rows 20, 30 and 50


def test_the_newest_valid_force_of_each_gauge_skips_rows_that_were_not_finite() -> None:
    ratio = np.tile(QuarterBridge().ratio(np.array([3.0e-4, 3.0e-4])), (100, 1))
    ratio[60:, 1] = np.nan  # gauge 1 has no valid output after row 50
    out = chain().process(block(ratio))
    newest = np.array([np.nan, np.nan])
    out.newest_valid_force(into=newest)
    assert newest.tolist() == [out.force[-1, 0], out.force[5, 1]]
    nothing_valid = chain().process(block(np.full((10, 2), np.nan)))
    nothing_valid.newest_valid_force(into=newest)
    assert newest.tolist() == [out.force[-1, 0], out.force[5, 1]]  # kept


def test_a_reading_where_the_bridge_equation_divides_by_zero_is_never_a_measurement() -> None:
    ratio = np.tile(QuarterBridge().ratio(np.array([3.0e-4, 3.0e-4])), (100, 1))
    ratio[30, 0] = -0.5  # 1 + 2 Vr = 0: the strain is infinite
    signal_chain = chain()
    out = signal_chain.process(block(ratio))
    assert signal_chain.counters.non_finite.tolist() == [1, 0]
    assert np.flatnonzero(~out.valid[:, 0]).tolist() == [3]
    assert np.isfinite(out.force[out.valid]).all()
    assert np.isfinite(out.strain).all()  # the filter held the last finite strain


def test_readings_at_the_converter_full_scale_are_counted_as_saturated() -> None:
    ratio = np.full((100, 2), -1.0e-3)
    ratio[10:15, 0] = -2.0e-3
    ratio[90, 0] = 2.5e-3
    signal_chain = chain()
    signal_chain.process(block(ratio))
    assert signal_chain.counters.saturated.tolist() == [6, 0]
    assert signal_chain.counters.samples == 100


def test_settings_refuse_a_publish_rate_that_does_not_divide_the_sample_rate() -> None:
    with pytest.raises(ChainSettingsError, match="whole number of times"):
        ChainSettings(low_pass=LowPassDesign(sample_rate_hz=1000.0), publish_rate_hz=300.0)


def test_settings_refuse_a_gap_timeout_shorter_than_a_sample() -> None:
    with pytest.raises(ChainSettingsError, match="one sample period"):
        ChainSettings(low_pass=LowPassDesign(sample_rate_hz=1000.0), gap_timeout_s=0.0005)
