"""A station's learned band: least squares of each roller's relative force on the feed
terms that varied, prediction intervals that cover new samples at their nominal rate, the
band as supervisor parameters and back, where it holds, and a departure's onset telling a
step with the load from a gauge's slow drift.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipe_conveyor_monitor.detection.roller_band import (
    BandError,
    BandSettings,
    DepartureOnset,
    FeedPoint,
    RollerBand,
    fit_band,
    relative_forces,
)

pytestmark = pytest.mark.unit

TRUE_BETA = np.array([[1.05, 0.95], [0.10, -0.05], [-0.02, 0.01]])
"""Two rollers' coefficients on (1, fill ratio, belt speed)."""
SCATTER = np.array([0.010, 0.004])


def draws(
    rng: np.random.Generator, n: int, *, speeds: tuple[float, float] = (1.5, 3.0)
) -> tuple[np.ndarray, list[FeedPoint]]:
    fill = rng.uniform(0.3, 0.8, n)
    speed = rng.uniform(*speeds, n)
    x = np.column_stack([np.ones(n), fill, speed])
    relative = x @ TRUE_BETA + rng.normal(0.0, SCATTER, (n, 2))
    return relative, [FeedPoint(float(f), float(v)) for f, v in zip(fill, speed, strict=True)]


def test_the_fit_recovers_each_rollers_coefficients_and_scatter() -> None:
    relative, feeds = draws(np.random.default_rng(1), 4000)
    band = fit_band(relative, feeds)
    assert band.terms == ("constant", "fill_ratio", "belt_speed")
    for k in range(2):
        standard_errors = SCATTER[k] * np.sqrt(np.diag(np.array(band.design)))
        error = np.abs(np.array(band.coefficients[k]) - TRUE_BETA[:, k])
        assert (error < 4 * standard_errors).all()
        assert band.scatter[k] == pytest.approx(SCATTER[k], rel=0.05)
    assert band.dof == 4000 - 3
    assert band.fill_ratio_range[0] >= 0.3
    assert band.fill_ratio_range[1] <= 0.8


def test_the_95_percent_interval_covers_new_samples_95_percent_of_the_time() -> None:
    """2,000 seeded fits of 12 samples each, one new sample per fit: the count inside
    is binomial (n 2000, p 0.95), whose standard deviation is 0.5 %; the band is 3 of it.
    """
    rng = np.random.default_rng(2)
    inside = 0
    trials = 2000
    for _ in range(trials):
        relative, feeds = draws(rng, 13)
        band = fit_band(relative[:12], feeds[:12])
        (first, _) = band.intervals(feeds[12])
        inside += abs(relative[12, 0] - first.centre) <= first.half_width
    assert 0.935 <= inside / trials <= 0.965


def test_a_feed_term_that_did_not_vary_is_not_fitted() -> None:
    rng = np.random.default_rng(3)
    relative, feeds = draws(rng, 200, speeds=(2.0, 2.0))
    assert fit_band(relative, feeds).terms == ("constant", "fill_ratio")
    unheard = [FeedPoint(f.fill_ratio) for f in feeds]
    band = fit_band(relative, unheard)
    assert (band.terms, band.belt_speed_range) == (("constant", "fill_ratio"), None)
    steady = [FeedPoint(0.5, 2.0)] * 200
    assert fit_band(relative, steady).terms == ("constant",)


def test_too_few_samples_or_feeds_are_refused() -> None:
    relative, feeds = draws(np.random.default_rng(4), 3)
    with pytest.raises(BandError, match="3 samples for 3 terms"):
        fit_band(relative, feeds)
    with pytest.raises(BandError, match="one feed per sample"):
        fit_band(relative, feeds[:2])


def test_the_band_is_the_supervisors_parameters_and_back() -> None:
    band = fit_band(*draws(np.random.default_rng(5), 300))
    assert RollerBand.from_settings(band.settings(), 2) == band
    assert RollerBand.from_settings(BandSettings(), 6) is None  # no band learned
    with pytest.raises(BandError, match=r"6 coefficients .* for 3 rollers"):
        RollerBand.from_settings(band.settings(), 3)
    no_range = dataclasses.replace(band.settings(), fill_ratio_range=(0.3,))
    with pytest.raises(BandError, match="two numbers"):
        RollerBand.from_settings(no_range, 2)


def test_a_band_holds_only_over_the_feed_it_was_learned_on() -> None:
    band = fit_band(*draws(np.random.default_rng(6), 300))
    low, high = band.fill_ratio_range
    assert band.outside(FeedPoint((low + high) / 2, 2.0)) == ""
    assert band.outside(FeedPoint(high * 1.04, 2.0)) == ""  # within the 5 % margin
    assert "fill ratio" in band.outside(FeedPoint(high * 1.2, 2.0))
    assert "belt speed 5 m/s outside" in band.outside(FeedPoint(0.5, 5.0))
    assert band.outside(FeedPoint(0.5)) == "no belt speed heard"


def test_relative_forces_are_over_the_rings_median() -> None:
    assert relative_forces([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]) == pytest.approx(
        [1 / 3.5, 2 / 3.5, 3 / 3.5, 4 / 3.5, 5 / 3.5, 6 / 3.5]
    )
    assert relative_forces([0.0, 0.0, 0.0, 1.0]) is None  # an empty belt: no ring to compare


def onset(excess: list[tuple[float, float]], span: float = 30.0) -> DepartureOnset:
    found = DepartureOnset(span)
    for t, e in excess:
        found.take("roller_3", e, t)
    return found


def test_a_step_within_the_span_is_sudden_and_a_ramp_slow() -> None:
    times = np.arange(0.0, 120.0, 0.5)
    step = onset([(t, 2.0 if t >= 90.0 else 0.0) for t in times])
    sudden, evidence = step.sudden("roller_3", 119.5)
    assert sudden
    assert "+2.00 N off its band" in evidence
    assert "within 30 s" in evidence
    ramp = onset([(t, 0.002 * t) for t in times])  # 2 mN/s: a gauge's zero drifting
    sudden, evidence = ramp.sudden("roller_3", 119.5)
    assert not sudden
    assert "slow, as a gauge's zero drifts" in evidence


def test_without_two_spans_of_history_a_departure_is_not_called_a_drift() -> None:
    young = onset([(t, 0.002 * t) for t in np.arange(0.0, 40.0, 0.5)])
    sudden, evidence = young.sudden("roller_3", 39.5)
    assert sudden
    assert "too soon to tell a drift" in evidence
