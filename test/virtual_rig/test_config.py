"""The rig's configuration is read strictly: every mistake is one error naming the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rig_configs import STUDY_RIG, study_rig, tiny_rig, write_rig

from pipe_conveyor_monitor.virtual_rig.config import load_rig_config, rig_config_from
from pipe_conveyor_monitor.virtual_rig.errors import RigConfigError

pytestmark = pytest.mark.unit


def test_the_study_rig_is_the_studys_setup_with_softened_coal() -> None:
    config = load_rig_config(STUDY_RIG)
    assert config.inner_diameter == 0.25
    assert config.material.shear_modulus == 1.98e9  # written 1.98e9, read as a number
    assert config.softened_shear_modulus == 2.0e5
    assert [case.particle_size for case in config.cases] == [0.01, 0.02, 0.03, 0.04, 0.05]
    assert config.timing.step == 3.0e-4
    assert config.reference is not None
    assert config.reference.forces[0] == 31.5
    assert config.scaling_note == (
        "stiffness scaled: material shear modulus 1.98e+09 Pa simulated as 2e+05 Pa (x 0.000101)"
    )


def test_an_unknown_key_is_named_with_its_section(tmp_path: Path) -> None:
    document = tiny_rig()
    document["patch"]["angle_deg"] = 90
    with pytest.raises(RigConfigError, match=r"unknown key\(s\) patch\.angle_deg"):
        load_rig_config(write_rig(tmp_path / "rig.yaml", document))


def test_a_missing_key_and_a_value_out_of_range_are_named() -> None:
    document = tiny_rig()
    del document["material"]["friction"]
    with pytest.raises(RigConfigError, match=r"material\.friction: missing"):
        rig_config_from(document)
    with pytest.raises(RigConfigError, match=r"belt_speed = -2: outside \(0, 20\)"):
        rig_config_from(tiny_rig(belt_speed=-2.0))
    with pytest.raises(RigConfigError, match=r"tube\.inner_diameter = 'wide'"):
        rig_config_from(tiny_rig(tube={"inner_diameter": "wide", "belt_thickness": 0.01}))
    with pytest.raises(RigConfigError, match=r"seed = 1.5"):
        rig_config_from(tiny_rig(seed=1.5))
    document = tiny_rig()
    document["belt"]["poisson_ratio"] = math.nan
    with pytest.raises(RigConfigError, match=r"poisson_ratio = nan"):
        rig_config_from(document)


def test_the_column_is_a_height_or_a_fill_ratio_never_both() -> None:
    both = {"height": 1.0, "fill_ratio": 0.7, "section_length": 1.0, "packing_fraction": 0.6}
    with pytest.raises(RigConfigError, match="exactly one of height"):
        rig_config_from(tiny_rig(column=both))
    by_fill = tiny_rig(column={"fill_ratio": 0.7, "section_length": 1.0, "packing_fraction": 0.6})
    with pytest.raises(RigConfigError, match=r"mass_flow: follows from column\.fill_ratio"):
        rig_config_from(by_fill)
    del by_fill["mass_flow"]
    fill = rig_config_from(by_fill)
    assert fill.column.fill_ratio == 0.7
    assert fill.column.height is None
    # m_dot = fill x pi D1^2 / 4 x rho x v: 0.7 x 5.027e-3 m^2 x 1200 kg/m^3 x 2 m/s
    assert fill.mass_flow == pytest.approx(8.4446, rel=1e-4)


def test_a_sphere_too_large_for_the_tube_and_a_window_after_the_run_are_refused() -> None:
    with pytest.raises(RigConfigError, match="not below half the tube's inner diameter"):
        rig_config_from(tiny_rig(sizes={"diameters": [0.04], "spread": 0.0}))
    with pytest.raises(RigConfigError, match="steady_from must end before"):
        rig_config_from(tiny_rig(time={**tiny_rig()["time"], "steady_from": 0.5}))
    with pytest.raises(RigConfigError, match="top must lie above bottom"):
        rig_config_from(tiny_rig(patch={"angle": 1.0, "bottom": 0.03, "top": 0.01}))


def test_a_fractal_distribution_is_a_case_of_its_own() -> None:
    sizes = {"fractal": [{"q": 2.5, "d_min": 0.004, "d_max": 0.01}]}
    (case,) = rig_config_from(tiny_rig(sizes=sizes)).cases
    assert case.name == "fractal_q2.5_4-10mm"
    assert case.particle_size == 0.01
    assert case.smallest_diameter == 0.004
    with pytest.raises(RigConfigError, match=r"sizes\.fractal\[0\]\.q = 3.5"):
        rig_config_from(tiny_rig(sizes={"fractal": [{"q": 3.5, "d_min": 0.004, "d_max": 0.01}]}))


def test_a_file_that_is_not_yaml_is_one_error(tmp_path: Path) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text("tube: [unclosed", encoding="utf-8")
    with pytest.raises(RigConfigError, match="cannot read the rig configuration"):
        load_rig_config(path)
    path.write_text("- a list\n", encoding="utf-8")
    with pytest.raises(RigConfigError, match="the file: expected a mapping"):
        load_rig_config(path)
    assert study_rig()["name"] == "study_rig"
