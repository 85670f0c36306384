"""The rig's configuration is read strictly: every mistake is one error naming the key."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator
from rig_configs import REPO, STUDY_RIG, TINY_RIG, study_rig, tiny_rig, write_rig

import pipe_conveyor_monitor
from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE
from pipe_conveyor_monitor.virtual_rig.case_run import case_cost
from pipe_conveyor_monitor.virtual_rig.config import (
    SCHEMA,
    PatchSpan,
    load_rig_config,
    read_rig_document,
    rig_config_from,
)
from pipe_conveyor_monitor.virtual_rig.errors import RigConfigError

pytestmark = pytest.mark.unit

PACKAGE = Path(pipe_conveyor_monitor.__file__).parent


def test_the_study_rig_is_the_studys_setup_with_softened_coal() -> None:
    config = load_rig_config(STUDY_RIG)
    assert config.inner_diameter == 0.25
    assert config.material.shear_modulus == 1.98e9  # written 1.98e9, read as a number
    assert config.softened_shear_modulus == 2.0e5
    assert [case.particle_size for case in config.cases] == [0.01, 0.02, 0.03, 0.04, 0.05]
    assert config.timing.step == 3.0e-4
    (reference,) = config.references
    assert reference.forces[0] == 31.5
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


def test_the_column_is_one_of_a_height_a_count_or_a_fill_ratio() -> None:
    both = {"height": 1.0, "fill_ratio": 0.7, "section_length": 1.0, "packing_fraction": 0.6}
    with pytest.raises(RigConfigError, match="exactly one of height"):
        rig_config_from(tiny_rig(column=both))
    by_fill = tiny_rig(column={"fill_ratio": 0.7, "section_length": 1.0, "packing_fraction": 0.6})
    with pytest.raises(RigConfigError, match=r"mass_flow: follows from column\.fill_ratio"):
        rig_config_from(by_fill)
    del by_fill["mass_flow"]
    first = rig_config_from(by_fill).cases[0]
    assert first.column.fill_ratio == 0.7
    assert first.column.height is None
    # m_dot = fill x pi D1^2 / 4 x rho x v: 0.7 x 5.027e-3 m^2 x 1200 kg/m^3 x 2 m/s
    assert first.mass_flow == pytest.approx(8.4446, rel=1e-4)
    count_and_height = {"spheres": 12000, "height": 1.0, "packing_fraction": 0.6}
    with pytest.raises(RigConfigError, match="exactly one of height"):
        rig_config_from(tiny_rig(column=count_and_height))


def test_listed_heights_fill_ratios_and_belt_speeds_are_one_case_each() -> None:
    heights = rig_config_from(tiny_rig(column={"height": [0.05, 0.1], "packing_fraction": 0.6}))
    assert [c.name for c in heights.cases] == [
        "d8mm_h0.05m",
        "d8mm_h0.1m",
        "d6mm_h0.05m",
        "d6mm_h0.1m",
    ]
    fills = tiny_rig(
        column={"fill_ratio": [0.4, 1.0], "section_length": 0.1, "packing_fraction": 0.6},
        belt_speed=[1.0, 2.0],
        sizes={"diameters": [0.008], "spread": 0.05},
    )
    del fills["mass_flow"]
    cases = rig_config_from(fills).cases
    assert [c.name for c in cases] == [
        "d8mm_fill0.4_v1m_s",
        "d8mm_fill0.4_v2m_s",
        "d8mm_fill1_v1m_s",
        "d8mm_fill1_v2m_s",
    ]
    # the mass flow follows each case's fill ratio and belt speed
    full_tube = math.pi * 0.08**2 / 4.0 * 1200.0
    assert [c.mass_flow for c in cases] == pytest.approx(
        [0.4 * full_tube, 0.8 * full_tube, full_tube, 2.0 * full_tube]
    )
    assert [c.belt_speed for c in cases] == [1.0, 2.0, 1.0, 2.0]


def test_a_size_height_or_speed_listed_twice_is_refused_by_the_case_it_makes_twice() -> None:
    with pytest.raises(RigConfigError, match=r"^two cases named d8mm_v2m_s, d6mm_v2m_s: a size"):
        rig_config_from(tiny_rig(belt_speed=[2.0, 2.0]))
    with pytest.raises(RigConfigError, match=r"^two cases named d8mm: a size, column or belt"):
        rig_config_from(tiny_rig(sizes={"diameters": [0.008, 0.008], "spread": 0.05}))


def test_a_count_beyond_what_the_rig_takes_is_refused_before_anything_runs() -> None:
    config = rig_config_from(tiny_rig(column={"spheres": 3_000_000, "packing_fraction": 0.6}))
    with pytest.raises(RigConfigError, match=r"^column: more than 2,000,000 spheres$"):
        case_cost(config, config.cases[0])


def test_a_patch_by_length_sits_at_each_columns_mid_height() -> None:
    config = rig_config_from(tiny_rig(patch={"angle": 1.0, "length": 0.02}))
    span = config.patch.span(0.3)
    assert (span.bottom, span.top) == pytest.approx((0.14, 0.16))
    assert config.patch.span(0.01) == PatchSpan(0.0, 0.02)  # never below the floor
    with pytest.raises(RigConfigError, match="give bottom and top"):
        rig_config_from(tiny_rig(patch={"angle": 1.0, "bottom": 0.0, "top": 0.1, "length": 0.1}))
    with pytest.raises(RigConfigError, match=r"patch\.top: missing \(with bottom\)"):
        rig_config_from(tiny_rig(patch={"angle": 1.0, "bottom": 0.0}))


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


@pytest.mark.parametrize(
    ("change", "said"),
    [
        (
            {"tube": {"inner_diameter": math.inf, "belt_thickness": 0.01}},
            "tube.inner_diameter = inf: expected a finite number",
        ),
        ({"seed": 0}, "seed = 0: outside [1, inf)"),
        ({"seed": True}, "seed = True: expected an integer"),
        ({"name": "../etc"}, "name = '../etc': a plain name"),
        ({"name": "a..b"}, "name = 'a..b': a plain name"),
        ({"sizes": {"diameters": [], "spread": 0.0}}, "sizes.diameters: expected a non-empty list"),
        (
            {"sizes": {"diameters": [0.0], "spread": 0.0}},
            r"sizes.diameters[0] = 0: outside (0, inf)",
        ),
        ({"sizes": {"spread": 0.05}}, "sizes.diameters: missing (with spread)"),
        (
            {"column": {"height": 0.08, "section_length": 1.0, "packing_fraction": 0.6}},
            "column.fill_ratio: missing (with section_length)",
        ),
        (
            {"patch": {"angle": 7.0, "bottom": 0.01, "top": 0.03}},
            "patch.angle = 7: outside (0, 6.28319]",
        ),
        ({"stiffness_scaling": [2.0e5]}, "stiffness_scaling: expected a mapping, got list"),
        (
            {"reference": {"label": " ", "diameters": [0.01], "forces": [1.0]}},
            "reference.label = ' ': expected a non-empty text",
        ),
        (
            {"reference": [{"label": "a", "diameters": [0.01]}]},
            "reference[0].forces: missing",
        ),
        (
            {"column": {"height": [0.1, -0.2], "packing_fraction": 0.6}},
            "column.height[1] = -0.2: outside (0, inf)",
        ),
        (
            {"column": {"height": "tall", "packing_fraction": 0.6}},
            "column.height = 'tall': expected a number or a list of them",
        ),
        (
            {"column": {"spheres": 0, "packing_fraction": 0.6}},
            "column.spheres = 0: outside [1, inf)",
        ),
        (
            {"column": {"spheres": 1.5, "packing_fraction": 0.6}},
            "column.spheres = 1.5: expected an integer",
        ),
        ({"belt_speed": [2.0, 25.0]}, "belt_speed[1] = 25: outside (0, 20)"),
        ({"belt_speed": []}, "belt_speed: expected a non-empty list"),
        (
            {"time": {**TINY_RIG["time"], "fall_speed": 0.0}},
            "time.fall_speed = 0: outside (0, inf)",
        ),
    ],
)
def test_each_mistake_is_said_by_its_key_in_the_files_own_words(
    change: dict[str, object], said: str
) -> None:
    with pytest.raises(RigConfigError) as refused:
        rig_config_from(tiny_rig(**change))
    assert str(refused.value).startswith(said)


def test_a_column_by_height_needs_the_mass_flow_it_stands_for() -> None:
    document = tiny_rig()
    del document["mass_flow"]
    with pytest.raises(
        RigConfigError, match=r"^mass_flow: missing \(with column\.height or column\.spheres\)$"
    ):
        rig_config_from(document)


def test_the_schema_is_a_valid_json_schema_and_bounds_the_belt_speed_as_the_suite_does() -> None:
    schema = json.loads((PACKAGE / "virtual_rig" / SCHEMA).read_text(encoding="utf-8"))
    Draft202012Validator.check_schema(schema)
    assert schema["properties"]["belt_speed"]["exclusiveMaximum"] == BELT_SPEED_RANGE[1]
    assert schema["properties"]["patch"]["properties"]["angle"]["maximum"] == 2 * math.pi


def test_the_shipped_rigs_and_the_docs_sample_rig_are_valid_by_the_schema_alone() -> None:
    schema = json.loads((PACKAGE / "virtual_rig" / SCHEMA).read_text(encoding="utf-8"))
    shipped = sorted((REPO / "config" / "virtual_rig").glob("*.yaml"))
    assert len(shipped) == 4
    for path in [*shipped, REPO / "docs" / "samples" / "deep_column.yaml"]:
        Draft202012Validator(schema).validate(read_rig_document(path))
        load_rig_config(path)


def test_the_studys_protocol_keeps_12000_spheres_and_the_study_rigs_setup() -> None:
    protocol = load_rig_config(REPO / "config" / "virtual_rig" / "study_protocol.yaml")
    rig = load_rig_config(STUDY_RIG)
    assert {case.column.spheres for case in protocol.cases} == {12_000}
    assert [c.particle_size for c in protocol.cases] == [c.particle_size for c in rig.cases]
    for same in ("inner_diameter", "density", "material", "belt", "softened_shear_modulus"):
        assert getattr(protocol, same) == getattr(rig, same), same
    assert protocol.timing.step == rig.timing.step
    assert {case.belt_speed for case in protocol.cases} == {2.0}
    assert protocol.patch.length == 0.1
    assert protocol.patch.angle == rig.patch.angle
    labels = [curve.label for curve in protocol.references]
    assert labels == ["study's DEM (rated 600 t/h)", "virtual rig, 1 m column (study_rig.yaml)"]
    # the 1 m column's curve is the study rig's shipped results
    with (REPO / "config" / "calibration" / "virtual_rig_study_rig.csv").open() as stream:
        measured = [round(float(row["lateral_force_n"]), 2) for row in csv.DictReader(stream)]
    assert list(protocol.references[1].forces) == measured
