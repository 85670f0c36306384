"""The sphere count follows from the column, or the column's height from a fixed count, and
the loose start has every sphere inside the tube and apart from every other.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rig_configs import study_rig, tiny_rig

from pipe_conveyor_monitor.virtual_rig.config import rig_config_from
from pipe_conveyor_monitor.virtual_rig.packing import (
    case_diameters,
    column_height,
    draw_diameters,
    loose_bed,
    solid_volume,
)

pytestmark = pytest.mark.unit


def test_a_one_metre_column_of_10_mm_coal_needs_about_62000_spheres_not_12000() -> None:
    config = rig_config_from(study_rig())
    volume = solid_volume(config, config.cases[0])
    assert volume == pytest.approx(0.66 * math.pi * 0.125**2 * 1.0)
    counts = {}
    for case in config.cases:
        diameters = draw_diameters(case, volume, np.random.default_rng(1))
        held = math.pi / 6.0 * float(np.sum(diameters**3))
        assert volume <= held < volume + math.pi / 6.0 * case.largest_diameter**3
        counts[case.name] = len(diameters)
    assert counts["d10mm"] == pytest.approx(62_000, rel=0.02)
    assert counts["d50mm"] == pytest.approx(495, rel=0.03)
    # and 12,000 spheres of 10 mm stand about 0.25 m tall at the same packing
    height = 12_000 * math.pi / 6.0 * 0.01**3 / (0.66 * config.tube_area)
    assert height == pytest.approx(0.19, abs=0.02)


def test_a_fixed_count_of_12000_spheres_stands_0_19_m_tall_at_10_mm_and_24_m_at_50_mm() -> None:
    document = study_rig()
    document["column"] = {"spheres": 12_000, "packing_fraction": 0.66}
    config = rig_config_from(document)
    heights = {}
    for case in config.cases:
        diameters = case_diameters(config, case, np.random.default_rng(1))
        assert len(diameters) == 12_000
        heights[case.name] = column_height(config, case, diameters)
    # h = N pi d^3 / 6 / (0.66 pi D1^2 / 4), the spread's mean d^3 within 1 %
    for case in config.cases:
        expected = 12_000 * case.particle_size**3 / 0.25**2 * 4.0 / (6.0 * 0.66)
        assert heights[case.name] == pytest.approx(expected, rel=0.01)
    assert heights["d10mm"] == pytest.approx(0.194, abs=0.002)
    assert heights["d50mm"] == pytest.approx(24.2, abs=0.3)


def test_fractal_sizes_follow_the_power_law_of_their_q() -> None:
    sizes = {"fractal": [{"q": 2.5, "d_min": 0.002, "d_max": 0.02}]}
    (case,) = rig_config_from(tiny_rig(sizes=sizes)).cases
    diameters = draw_diameters(case, 2e-3, np.random.default_rng(3))
    assert diameters.min() >= 0.002
    assert diameters.max() <= 0.02
    grid = np.geomspace(0.0025, 0.008, 8)
    # N(> d) = N (d^-Q - d_max^-Q) / (d_min^-Q - d_max^-Q): add back the truncation
    truncation = len(diameters) * 0.02**-2.5 / (0.002**-2.5 - 0.02**-2.5)
    larger = np.array([(diameters > d).sum() for d in grid]) + truncation
    slope = np.polyfit(np.log(grid), np.log(larger), 1)[0]
    assert slope == pytest.approx(-2.5, abs=0.1)


def test_the_loose_bed_has_every_sphere_inside_the_tube_and_none_touching() -> None:
    config = rig_config_from(
        tiny_rig(sizes={"fractal": [{"q": 2.2, "d_min": 0.004, "d_max": 0.012}]})
    )
    rng = np.random.default_rng(5)
    bed = loose_bed(draw_diameters(config.cases[0], 1e-4, rng), config.tube_radius, rng)
    radii = bed.diameters / 2.0
    axis_distance = np.hypot(bed.positions[:, 0], bed.positions[:, 1])
    assert np.all(axis_distance + radii <= config.tube_radius)
    assert np.all(bed.positions[:, 2] - radii >= 0.0)
    gaps = np.linalg.norm(bed.positions[:, None, :] - bed.positions[None, :, :], axis=2)
    gaps -= radii[:, None] + radii[None, :]
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() > 0.0
    assert np.all(bed.positions[:, 2] + radii <= bed.height)
