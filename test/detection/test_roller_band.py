"""A station's learned band: least squares of each roller's relative force on the feed
terms that varied, prediction intervals that cover new samples at their nominal rate, the
band as supervisor parameters and back, where it holds, and a departure's onset telling a
step with the load from a gauge's slow drift.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from pipe_conveyor_monitor.detection.roller_band import (
    BandError,
    BandReading,
    BandSettings,
    DepartureOnset,
    FeedPoint,
    RollerBand,
    RollerInterval,
    departed_roller,
    fit_band,
    relative_forces,
)

pytestmark = pytest.mark.unit

TRUE_BETA = np.array([[1.05, 0.95], [0.10, -0.05], [-0.02, 0.01]])
"""Two rollers' coefficients on (1, fill ratio, belt speed)."""
SHARE = np.array([0.004, 0.002])
"""Each roller's scatter as a share of the ring's force (a_k, 1)."""
FORCE = np.array([0.3, 0.2])
"""Each roller's scatter as a constant force (b_k, N)."""

Draws = tuple[np.ndarray, list[FeedPoint], np.ndarray]


def draws(rng: np.random.Generator, n: int, *, speeds: tuple[float, float] = (1.5, 3.0)) -> Draws:
    """``n`` independent samples: relative forces, feeds and the ring's median (N)."""
    fill = rng.uniform(0.3, 0.8, n)
    speed = rng.uniform(*speeds, n)
    median = 20.0 + 60.0 * fill  # N: a fuller belt, a heavier ring
    x = np.column_stack([np.ones(n), fill, speed])
    sd = np.sqrt(SHARE**2 + np.outer(1.0 / median**2, FORCE**2))
    relative = x @ TRUE_BETA + rng.normal(0.0, 1.0, (n, 2)) * sd
    feeds = [FeedPoint(float(f), float(v)) for f, v in zip(fill, speed, strict=True)]
    return relative, feeds, median


def fitted(found: Draws) -> RollerBand:
    relative, feeds, median = found
    return fit_band(relative, feeds, list(median))


def test_the_fit_recovers_each_rollers_coefficients_and_both_parts_of_its_scatter() -> None:
    found = draws(np.random.default_rng(1), 20000)
    band = fitted(found)
    assert band.terms == ("constant", "fill_ratio", "belt_speed")
    for k in range(2):
        error = np.abs(np.array(band.coefficients[k]) - TRUE_BETA[:, k])
        assert (error < 1e-3).all()
        assert band.scatter[k] == pytest.approx(SHARE[k], rel=0.1)
        assert band.scatter_force[k] == pytest.approx(FORCE[k], rel=0.1)
    assert 19000 < band.independent_samples <= 20000  # independent draws: hardly correlated
    assert band.fill_ratio_range[0] >= 0.3
    assert band.fill_ratio_range[1] <= 0.8


def held(band: RollerBand, rng: np.random.Generator, points: int = 200) -> float:
    """The share of the first roller's normal readings ``band`` holds: at random feeds, the
    normal distribution's probability between the band's edges, averaged.
    """
    _, feeds, median = draws(rng, points)
    x = np.array([[1.0, f.fill_ratio, f.belt_speed or 0.0] for f in feeds])
    mean = x @ TRUE_BETA[:, 0]
    sd = np.sqrt(SHARE[0] ** 2 + (FORCE[0] / median) ** 2)
    bands = [band.intervals(feed, float(m))[0] for feed, m in zip(feeds, median, strict=True)]
    low = np.array([b.centre - b.half_width for b in bands])
    high = np.array([b.centre + b.half_width for b in bands])
    return float(np.mean(stats.norm.cdf((high - mean) / sd) - stats.norm.cdf((low - mean) / sd)))


def test_the_band_holds_95_percent_of_normal_readings_with_99_percent_confidence() -> None:
    """400 seeded fits of 200 samples each: the share of fits whose band holds at least
    95 % of the readings is binomial (n 400, p 0.99) if the band is right, standard
    deviation 0.5 %: at least 4 of them below it.
    """
    rng = np.random.default_rng(2)
    fits = 400
    holding = sum(held(fitted(draws(rng, 200)), rng) >= 0.95 for _ in range(fits))
    assert holding / fits >= 0.97


def test_autocorrelated_samples_count_as_fewer_degrees_of_freedom() -> None:
    """Each sample repeated four times (a 2 s window read every 0.5 s) is worth a
    quarter: the band widens as for n / 4.
    """
    relative, feeds, median = draws(np.random.default_rng(3), 400)
    once = fitted((relative, feeds, median))
    repeated = fitted(
        (np.repeat(relative, 4, axis=0), [f for f in feeds for _ in range(4)], np.repeat(median, 4))
    )
    assert repeated.independent_samples < 0.5 * 4 * once.independent_samples


def test_a_feed_term_that_did_not_vary_is_not_fitted() -> None:
    rng = np.random.default_rng(3)
    relative, feeds, median = draws(rng, 200, speeds=(2.0, 2.0))
    assert fitted((relative, feeds, median)).terms == ("constant", "fill_ratio")
    unheard = [FeedPoint(f.fill_ratio) for f in feeds]
    band = fitted((relative, unheard, median))
    assert (band.terms, band.belt_speed_range) == (("constant", "fill_ratio"), None)
    steady = [FeedPoint(0.5, 2.0)] * 200
    assert fitted((relative, steady, median)).terms == ("constant",)


def test_too_few_samples_or_feeds_are_refused() -> None:
    relative, feeds, median = draws(np.random.default_rng(4), 5)
    with pytest.raises(BandError, match="5 samples for 3 terms"):
        fitted((relative, feeds, median))
    with pytest.raises(BandError, match="one feed and one median force per sample"):
        fitted((relative, feeds[:2], median))


def test_the_band_is_the_supervisors_parameters_and_back() -> None:
    band = fitted(draws(np.random.default_rng(5), 300))
    assert RollerBand.from_settings(band.settings(), 2) == band
    assert RollerBand.from_settings(BandSettings(), 6) is None  # no band learned
    with pytest.raises(BandError, match=r"6 coefficients .* for 3 rollers"):
        RollerBand.from_settings(band.settings(), 3)
    no_range = dataclasses.replace(band.settings(), fill_ratio_range=(0.3,))
    with pytest.raises(BandError, match="two numbers"):
        RollerBand.from_settings(no_range, 2)


def test_a_band_holds_only_over_the_feed_it_was_learned_on() -> None:
    band = fitted(draws(np.random.default_rng(6), 300))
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


def reading(departures: list[float]) -> BandReading:
    """Six rollers at ``departures`` half-widths off their centres (0.01 wide, 100 N ring)."""
    intervals = tuple(RollerInterval(1.0, 0.01) for _ in departures)
    return BandReading(tuple(1.0 + 0.01 * d for d in departures), intervals, 100.0)


def test_the_roller_out_on_its_own_is_named_and_two_neighbours_moving_apart_are_the_overlap() -> (
    None
):
    assert departed_roller(reading([0.2, -0.5, 0.9, 0.1, -0.3, 0.4])) is None  # all inside
    assert departed_roller(reading([0.2, 0.0, 3.0, 0.1, -0.9, 0.4])) == (2, None)  # one alone
    # the overlap turning from the first roller to the second: neighbours out, opposite ways
    assert departed_roller(reading([-2.5, 2.4, 0.1, 0.0, 0.2, -0.1])) is None
    # a misset second roller presses the belt off the fifth: named, its opposite the evidence
    assert departed_roller(reading([0.1, 3.0, 0.2, -0.3, -2.9, 0.0])) == (1, 4)
    assert departed_roller(reading([0.1, -3.0, 0.2, -0.3, 2.9, 0.0])) == (4, 1)  # pressing more
