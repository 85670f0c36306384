"""The virtual rig on LAMMPS, end to end: a tiny rig (two cases of a few hundred spheres,
seconds each) through the ``virtual_rig`` command, its outputs read back by the tools that
will open them: ``calibrate``, rosbags and Foxglove's readers, rerun's API.
"""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_files import decode_with_foxglove, read_with_rosbags
from rig_configs import tiny_rig, write_rig
from rrd_files import column_values, read_rrd

from pipe_conveyor_monitor.physics import janssen
from pipe_conveyor_monitor.virtual_rig.case_run import run_rig_case
from pipe_conveyor_monitor.virtual_rig.config import rig_config_from
from pipe_conveyor_monitor.virtual_rig.engine import RunningProcesses, find_engine

pytestmark = [pytest.mark.process, pytest.mark.slow]

BIN = Path(sys.prefix) / "bin"
CASES = ("d6mm", "d8mm")


def run_rig(directory: Path, document: dict[str, Any]) -> tuple[Path, str]:
    """``virtual_rig`` on ``document``: its results directory and what it printed."""
    config = write_rig(directory / "rig.yaml", document)
    result = subprocess.run(
        [str(BIN / "virtual_rig"), str(config), "--output", str(directory / "out")],
        cwd=directory,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return directory / "out", result.stdout


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The tiny rig's results directory and what the command printed."""
    return run_rig(tmp_path_factory.mktemp("rig"), tiny_rig())


def rows(output: Path) -> dict[str, dict[str, Any]]:
    with (output / "forces.csv").open(encoding="utf-8") as stream:
        return {row["case"]: row for row in csv.DictReader(stream)}


def patch_force(output: Path, case: str) -> np.ndarray[Any, np.dtype[np.float64]]:
    """The samples LAMMPS wrote: step, force (N)."""
    return np.loadtxt(output / case / "patch_force.txt", comments="#")


def test_the_bed_at_rest_presses_on_the_wall_between_janssens_eq_7_and_a_fluid(
    run: tuple[Path, str],
) -> None:
    """Tolerance, stated: eq. 7 with the study's stress ratio n (eq. 2, Walker ordering,
    0.298 for coal on rubber) is the lower bound, a fluid of the bed's bulk density (stress
    ratio 1) the upper one. A poured bed at rest sits well inside: its own stress ratio is
    about 0.75 (see the README's virtual rig section).
    """
    output, _ = run
    tube_radius, bottom, top = 0.04, 0.01, 0.03
    n = float(janssen.stress_ratio(0.6, 0.5, ordering=janssen.FrictionOrdering.WALKER))
    assert n == pytest.approx(0.298, abs=1e-3)
    for case, row in rows(output).items():
        height = float(row["bed_height_m"])
        bulk_density = float(row["packing_fraction"]) * 1200.0
        fluid = (
            2.0
            * math.pi
            * tube_radius
            * bulk_density
            * janssen.STANDARD_GRAVITY
            * ((height - bottom) ** 2 - (height - top) ** 2)
            / 2.0
        )
        static, expected = float(row["static_force_n"]), float(row["janssen_static_force_n"])
        # eq. 7 at this shallow depth is the fluid's force times n, to 2 %
        assert expected == pytest.approx(n * fluid, rel=0.02), case
        assert expected < static < fluid, case
        assert 0.5 < static / fluid < 0.95, case


def test_with_the_belt_running_the_wall_carries_the_column_by_friction(
    run: tuple[Path, str],
) -> None:
    """Tolerance, stated: within a factor 1.5 of rho_b g D1 / (4 f2) over the patch, the
    stress at which the belt's friction alone carries the column (this shallow bed, about
    one diameter deep, is carried in part by the floor: it sits below that, near 0.7).
    """
    output, _ = run
    for case, row in rows(output).items():
        bulk_density = float(row["packing_fraction"]) * 1200.0
        carried = 2.0 * math.pi * 0.04 * 0.02 * bulk_density * janssen.STANDARD_GRAVITY * 0.08 / 2.0
        assert float(row["carried_force_n"]) == pytest.approx(carried, rel=1e-4), case
        assert 1 / 1.5 < float(row["lateral_force_n"]) / carried < 1.5, case


def test_the_force_is_steady_with_the_belt_running_and_its_error_is_small(
    run: tuple[Path, str],
) -> None:
    output, _ = run
    for case, row in rows(output).items():
        mean, error = float(row["lateral_force_n"]), float(row["standard_error_n"])
        samples = patch_force(output, case)
        running = samples[samples[:, 0] * 2e-4 > 1.0 + 0.2, 1]  # settle 1 s, steady from 0.2 s
        assert mean == pytest.approx(running.mean(), rel=1e-5), case
        assert 0.0 < error < 0.2 * mean, case
        assert float(row["belt_speed_m_s"]) == 2.0


def test_the_report_states_the_sphere_counts_and_the_scaling(run: tuple[Path, str]) -> None:
    output, printed = run
    assert "stiffness scaled: material shear modulus 1.98e+09 Pa simulated as 2e+05 Pa" in printed
    assert re.search(r"time step 0.0002 s = 0\.2\d\d x the Rayleigh critical step", printed)
    table = rows(output)
    # the same solid volume in smaller spheres: (8/6)^3 as many
    ratio = int(table["d6mm"]["spheres"]) / int(table["d8mm"]["spheres"])
    assert ratio == pytest.approx((8 / 6) ** 3, rel=0.05)
    for case, row in table.items():
        assert re.search(rf"{case} +{int(row['spheres']):,d} spheres .* done", printed), case
        assert row["stiffness"].startswith("stiffness scaled")
    assert (output / "force_vs_size.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (output / ".virtual_rig.lock").exists()


def test_the_csv_is_calibrated_as_it_is(run: tuple[Path, str]) -> None:
    output, _ = run
    result = subprocess.run(
        [str(BIN / "calibrate"), str(output / "forces.csv"), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["summary"]["rows"] == 2
    assert 2.0 < report["fractal_dimension"]["value"] < 3.0
    (ignored,) = [w["message"] for w in report["warnings"] if w["name"] == "ignored_columns"]
    assert ignored.startswith("column(s) 'standard_error_n', 'case', 'spheres'")
    assert "'stiffness'" in ignored


def test_each_case_is_an_mcap_that_rosbags_and_foxglove_read(run: tuple[Path, str]) -> None:
    output, _ = run
    paths = [output / f"{case}.mcap" for case in CASES]
    recorded = read_with_rosbags(paths)
    for case, path in zip(CASES, paths, strict=True):
        forces = [
            r.message
            for r in recorded
            if r.topic == "/belt/lateral_force" and r.message.header.frame_id == case
        ]
        samples = patch_force(output, case)
        assert [f.wrench.force.x for f in forces] == pytest.approx(samples[:, 1].tolist())
        assert forces[0].header.stamp.nanosec == round(samples[0, 0] * 2e-4 * 1e9)
        with path.open("rb") as stream:
            (metadata,) = list(make_reader(stream).iter_metadata())
        assert metadata.name == "virtual_rig"
        assert metadata.metadata["stiffness"].startswith("stiffness scaled")
        assert metadata.metadata["case"] == case
        banner = (output / case / "log.lammps").read_text(encoding="utf-8").splitlines()[0]
        assert metadata.metadata["engine"] == f"{banner}, pair_style granular"
    decoded = decode_with_foxglove(paths)
    assert decoded["/belt/lateral_force"] == sum(len(patch_force(output, c)) for c in CASES)
    assert set(decoded) == {
        "/belt/lateral_force",
        "/feed/particle_size",
        "/feed/mass_flow",
        "/belt/speed",
    }


def test_each_case_is_an_rrd_that_rerun_reads(run: tuple[Path, str]) -> None:
    output, _ = run
    table = read_rrd(output / "d8mm.rrd")
    forces = column_values(table, "/conveyor/force/measured/d8mm")
    assert forces == pytest.approx(patch_force(output, "d8mm")[:, 1].tolist())
    warnings = [c for c in table.column_names if c.startswith("/conveyor/warnings")]
    assert warnings, table.column_names


def test_a_fractal_distribution_settles_with_the_sizes_it_was_drawn_with(tmp_path: Path) -> None:
    document = tiny_rig(
        sizes={"fractal": [{"q": 2.5, "d_min": 0.004, "d_max": 0.01}]},
        column={"height": 0.03, "packing_fraction": 0.6},
        patch={"angle": 6.283185307179586, "bottom": 0.005, "top": 0.015},
    )
    document["time"] |= {"step": 1.5e-4, "settle": 0.4, "belt": 0.3, "steady_from": 0.1}
    config = rig_config_from(document)
    result = run_rig_case(
        config,
        config.cases[0],
        directory=tmp_path / "case",
        engine=find_engine(),
        ranks=1,
        on_progress=lambda _spheres, _share: None,
        running=RunningProcesses(),
    )
    settled = np.loadtxt(tmp_path / "case" / "settled_bed.txt", skiprows=9)
    diameters = settled[:, 4]
    assert len(diameters) == result.bed.spheres
    assert diameters.min() >= 0.004
    assert diameters.max() <= 0.01
    assert np.median(diameters) < 0.006  # N(> d) ~ d^-2.5: most spheres are small
    assert result.steady.samples >= 20
    assert result.steady.mean > 0.0


def test_a_fixed_count_sets_the_columns_height_and_the_report_states_it(tmp_path: Path) -> None:
    document = tiny_rig(
        column={"spheres": 500, "packing_fraction": 0.6},
        sizes={"diameters": [0.008], "spread": 0.05},
        patch={"angle": 2.0 * math.pi, "length": 0.01},
    )
    document["time"]["fall_speed"] = 1.0
    output, printed = run_rig(tmp_path, document)
    (row,) = rows(output).values()
    assert int(row["spheres"]) == 500
    settled = np.loadtxt(output / "d8mm" / "settled_bed.txt", skiprows=9)
    # h = sum(pi d^3 / 6) / (0.6 pi D1^2 / 4), from the spheres the run settled
    height = float((math.pi / 6.0 * settled[:, 4] ** 3).sum()) / (0.6 * math.pi * 0.04**2)
    assert float(row["column_height_m"]) == pytest.approx(height, abs=1e-4)
    assert 0.75 < float(row["bed_height_m"]) / height < 1.25
    # the patch, 0.01 m tall, at the column's mid-height
    assert float(row["patch_bottom_m"]) == pytest.approx(height / 2.0 - 0.005, abs=1e-4)
    assert float(row["patch_top_m"]) == pytest.approx(height / 2.0 + 0.005, abs=1e-4)
    report = printed[printed.index("case  spheres column m") :]
    (line,) = [line for line in report.splitlines() if line.strip().startswith("d8mm ")]
    assert line.split()[1:4] == [
        "500",
        f"{height:.3f}",
        f"{height / 2 - 0.005:.3g}-{height / 2 + 0.005:.3g}",
    ]
    assert "patch (6.283 rad, 0.01 m at each column's mid-height)" in printed
    # the fall was capped while settling, and only then
    script = (output / "d8mm" / "in.virtual_rig").read_text(encoding="utf-8").splitlines()
    drag, undrag, belt_run = (
        script.index(next(s for s in script if s.startswith("fix settle_drag all viscous"))),
        script.index("unfix settle_drag"),
        len(script) - 1,
    )
    assert drag < undrag < belt_run
    assert script[belt_run].startswith("run ")


def test_force_rises_with_depth_below_a_fluids_at_rest_and_with_the_belt_running(
    tmp_path: Path,
) -> None:
    """Tolerance, stated: each deeper patch presses harder than the one above it, and every
    patch less than a fluid of the bed's bulk density would (stress ratio 1), at rest and
    with the belt running; the report fits Janssen's saturation to both.
    """
    output, printed = run_rig(
        tmp_path,
        tiny_rig(
            column={"height": [0.02, 0.04, 0.08], "packing_fraction": 0.6},
            sizes={"diameters": [0.008], "spread": 0.05},
            patch={"angle": 2.0 * math.pi, "length": 0.01},
        ),
    )
    table = sorted(rows(output).values(), key=lambda row: float(row["bed_height_m"]))
    assert [row["case"] for row in table] == ["d8mm_h0.02m", "d8mm_h0.04m", "d8mm_h0.08m"]
    for column in ("static_force_n", "lateral_force_n"):
        forces = [float(row[column]) for row in table]
        assert forces[0] < forces[1] < forces[2], column
        for row, force in zip(table, forces, strict=True):
            top = float(row["bed_height_m"])
            bottom_depth = top - float(row["patch_bottom_m"])
            top_depth = max(0.0, top - float(row["patch_top_m"]))
            weight = float(row["packing_fraction"]) * 1200.0 * janssen.STANDARD_GRAVITY
            fluid = 2.0 * math.pi * 0.04 * weight * (bottom_depth**2 - top_depth**2) / 2.0
            assert 0.0 < force < fluid, (column, row["case"])
    assert re.search(r"depth law, .* over 3 cases", printed)
    assert re.search(r"at rest: sigma_inf = \S+ \+- \S+ Pa, lambda = \S+ \+- \S+ m", printed)
    assert re.search(r"belt running: sigma_inf = \S+ \+- \S+ Pa", printed)
    assert (output / "force_vs_depth.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
