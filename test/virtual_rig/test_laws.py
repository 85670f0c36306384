"""The laws' fits recover the constants of data made by the laws themselves, with errors
that cover the truth, and say whether the model's rate law holds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipe_conveyor_monitor.virtual_rig.laws import (
    DepthCase,
    RateCase,
    fit_janssen,
    fit_rate_law,
)

pytestmark = pytest.mark.unit

ARC = math.pi / 2.0 * 0.125  # a quarter of a 250 mm tube, m


def janssen_cases(saturation: float, length: float, noise: float, seed: int) -> list[DepthCase]:
    """Patches 0.1 m tall at the mid-height of columns 0.25-5.25 m tall, their forces by
    Janssen's law with ``noise`` (relative) Gaussian scatter, stated as their error.
    """
    rng = np.random.default_rng(seed)
    cases = []
    for height in (0.25, 0.5, 1.0, 2.0, 3.5, 5.25):
        top, bottom = height / 2.0 - 0.05, height / 2.0 + 0.05
        decay = math.exp(-top / length) - math.exp(-bottom / length)
        force = ARC * saturation * (0.1 - length * decay)
        cases.append(DepthCase(top, bottom, ARC, force * (1 + noise * rng.normal()), noise * force))
    return cases


def test_janssens_constants_are_recovered_from_exact_forces() -> None:
    # a bed of 800 kg/m^3 in a 250 mm tube, wall friction 0.5 and stress ratio 0.3:
    # sigma_inf = rho g D1 / (4 mu) = 981 Pa, lambda = D1 / (4 mu K) = 0.4167 m
    saturation = 800.0 * 9.80665 * 0.25 / (4.0 * 0.5)
    fit = fit_janssen(janssen_cases(saturation, 0.25 / (4.0 * 0.5 * 0.3), 0.0, 1))
    assert fit.saturation == pytest.approx(980.665, rel=1e-6)
    assert fit.length == pytest.approx(0.41667, rel=1e-4)
    assert fit.wall_friction(800.0, 0.25) == pytest.approx(0.5, rel=1e-6)
    assert fit.stress_ratio(800.0) == pytest.approx(0.3, rel=1e-6)


def test_janssens_length_is_within_two_errors_of_the_truth_in_most_noisy_sweeps() -> None:
    inside = 0
    for seed in range(200):
        fit = fit_janssen(janssen_cases(1100.0, 0.42, 0.05, seed))
        inside += abs(fit.length - 0.42) <= 1.96 * fit.length_error
    # 95 % nominal; six points and two constants: the band is wide
    assert 0.85 <= inside / 200 <= 0.99


def test_a_depth_law_needs_three_cases() -> None:
    with pytest.raises(ValueError, match="three cases"):
        fit_janssen(janssen_cases(1100.0, 0.42, 0.0, 1)[:2])


def rate_cases(k: float, m: float, noise: float, seed: int) -> list[RateCase]:
    rng = np.random.default_rng(seed)
    cases = []
    for fill in (0.4, 0.7, 1.0):
        for speed in (1.0, 2.0):
            force = 30.0 * fill**k * speed**m
            cases.append(RateCase(fill, speed, force * (1 + noise * rng.normal()), noise * force))
    return cases


def test_the_models_rate_law_holds_on_data_it_made() -> None:
    fit = fit_rate_law(rate_cases(1.0, 0.0, 0.02, 3))
    assert fit.fill_exponent == pytest.approx(1.0, abs=0.1)
    assert fit.speed_exponent == pytest.approx(0.0, abs=0.1)
    assert fit.fill_holds
    assert fit.speed_holds


def test_a_force_that_ignores_the_fill_ratio_fails_the_models_law() -> None:
    fit = fit_rate_law(rate_cases(0.1, 0.0, 0.02, 4))
    assert fit.fill_exponent == pytest.approx(0.1, abs=0.1)
    assert not fit.fill_holds
    assert fit.speed_holds


def test_the_rate_exponents_errors_cover_the_truth_at_their_nominal_rate() -> None:
    inside = sum(
        abs(fit.fill_exponent - 0.5) <= 1.96 * fit.fill_error
        for fit in (fit_rate_law(rate_cases(0.5, 0.3, 0.05, seed)) for seed in range(300))
    )
    assert 0.88 <= inside / 300 <= 0.995


def test_one_belt_speed_gives_the_fill_exponent_alone() -> None:
    cases = [c for c in rate_cases(0.8, 0.0, 0.0, 5) if c.belt_speed == 2.0]
    fit = fit_rate_law(cases)
    assert fit.fill_exponent == pytest.approx(0.8, rel=1e-9)
    assert math.isnan(fit.speed_error)
    with pytest.raises(ValueError, match="two fill ratios"):
        fit_rate_law([c for c in cases if c.fill_ratio == 0.4])
