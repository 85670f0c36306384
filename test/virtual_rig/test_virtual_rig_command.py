"""What the ``virtual_rig`` command does with a tired operator and a hostile machine: an
unstable step, a missing engine, a directory already in use, SIGTERM in the middle of a run.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rig_configs import REPO, study_rig, tiny_rig, write_rig
from small_filesystem import LEFT, namespaces_allowed, on_small_disk

from pipe_conveyor_monitor.virtual_rig.engine import (
    ENGINE_PINS,
    INSTALL_HINT,
    FinishedLog,
    find_engine,
    finished_log,
)
from pipe_conveyor_monitor.virtual_rig.errors import EngineMissingError

pytestmark = pytest.mark.process

BIN = Path(sys.prefix) / "bin"


def virtual_rig(*arguments: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / "virtual_rig"), *arguments],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )


def test_the_studys_unscaled_step_is_one_line_and_exit_2_before_anything_runs(
    tmp_path: Path,
) -> None:
    document = study_rig()
    del document["stiffness_scaling"]
    result = virtual_rig(str(write_rig(tmp_path / "study.yaml", document)), cwd=tmp_path)
    assert result.returncode == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith("virtual_rig: error: ")
    assert "time.step 0.0003 s is 23.8 x the Rayleigh critical step" in line
    assert not (tmp_path / "virtual_rig").exists()


def test_a_missing_engine_is_one_error_that_says_how_to_install_it(tmp_path: Path) -> None:
    with pytest.raises(EngineMissingError) as missing:
        find_engine(tmp_path)
    message = str(missing.value)
    assert f"MPI ({tmp_path}/bin/mpirun)" in message
    assert f"libmpi.so.12 ({tmp_path}/lib)" in message
    assert message.endswith(INSTALL_HINT)
    assert find_engine().lmp.is_file()  # and this environment has it


def test_a_directory_another_run_holds_is_refused(tmp_path: Path) -> None:
    config = write_rig(tmp_path / "tiny.yaml", tiny_rig())
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / ".virtual_rig.lock").write_text(f"{os.getpid()}\n", encoding="utf-8")
    result = virtual_rig(str(config), "--output", "out", cwd=tmp_path)
    assert result.returncode == 2
    assert (
        result.stderr
        == f"virtual_rig: error: out is in use by another virtual_rig (process {os.getpid()})\n"
    )


def test_an_unknown_case_is_refused_with_the_known_ones(tmp_path: Path) -> None:
    result = virtual_rig(
        str(write_rig(tmp_path / "t.yaml", tiny_rig())), "--case", "d9mm", cwd=tmp_path
    )
    assert result.returncode == 2
    assert result.stderr == "virtual_rig: error: no case d9mm; the configuration has d8mm, d6mm\n"


@pytest.mark.slow
def test_sigterm_stops_lammps_and_leaves_no_half_file_and_no_lock(tmp_path: Path) -> None:
    long_run = tiny_rig(
        sizes={"diameters": [0.008], "spread": 0.05},
        time={
            "step": 2.0e-4,
            "settle": 1.0,
            "belt": 20.0,
            "steady_from": 0.2,
            "sample_period": 0.01,
        },
    )
    config = write_rig(tmp_path / "tiny.yaml", long_run)
    # a lock left by a run that was killed (its process has ended): taken over
    ended = subprocess.Popen(["true"])
    ended.wait()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / ".virtual_rig.lock").write_text(f"{ended.pid}\n", encoding="utf-8")
    process = subprocess.Popen(
        [str(BIN / "virtual_rig"), str(config), "--output", "out"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    for line in process.stdout:
        if "d8mm" in line and "10." in line:  # a tenth of the run done: LAMMPS is stepping
            break
    case_directory = (tmp_path / "out" / "d8mm").resolve()
    assert _processes_in(case_directory), "LAMMPS should be running in the case's directory"
    process.send_signal(signal.SIGTERM)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 1
    assert "virtual_rig: SIGTERM: stopping the runs" in stderr
    assert "failed: d8mm: stopped by a signal" in stderr
    assert _processes_in(case_directory) == []
    leftovers = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert leftovers == ["d8mm"]  # no CSV of nothing, no partial file, no lock
    assert "0 case(s)" in stdout


def _processes_in(directory: Path) -> list[int]:
    """Processes whose working directory is ``directory``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if (entry / "cwd").readlink() == directory:
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.mark.slow
def test_a_finished_case_is_read_back_and_a_changed_one_runs_again(tmp_path: Path) -> None:
    short = tiny_rig(sizes={"diameters": [0.008], "spread": 0.05})
    config = write_rig(tmp_path / "tiny.yaml", short)
    first = virtual_rig(str(config), "--output", "out", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    forces = (tmp_path / "out" / "forces.csv").read_text(encoding="utf-8")
    again = virtual_rig(str(config), "--output", "out", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "spheres [##############################] reused" in again.stdout
    assert "not run again" in again.stdout
    assert (tmp_path / "out" / "forces.csv").read_text(encoding="utf-8") == forces
    write_rig(config, short | {"belt_speed": 1.5})
    changed = virtual_rig(str(config), "--output", "out", cwd=tmp_path)
    assert changed.returncode == 0, changed.stderr
    assert "] done" in changed.stdout
    assert "reused" not in changed.stdout
    assert (tmp_path / "out" / "forces.csv").read_text(encoding="utf-8") != forces


def test_only_a_log_with_lammps_closing_line_counts_as_finished(tmp_path: Path) -> None:
    log = tmp_path / "log.lammps"
    log.write_text(
        "LAMMPS (22 Jul 2025 - Update 4)\nrun 5000\nLoop time of 1.5 on 2 procs for 5000 steps"
        " with 900 atoms\nrun 2500\nLoop time of 0.75 on 2 procs for 2500 steps with 900 atoms\n",
        encoding="utf-8",
    )
    assert finished_log(log) is None
    log.write_text(log.read_text(encoding="utf-8") + "Total wall time: 1:02:03\n", encoding="utf-8")
    assert finished_log(log) == FinishedLog("LAMMPS (22 Jul 2025 - Update 4)", 3723.0, 2.25)
    assert finished_log(tmp_path / "absent") is None


@pytest.mark.parametrize(
    ("size", "stage"), [(100 * 1024, "LAMMPS's input"), (200 * 1024, "the outputs")]
)
@pytest.mark.slow
def test_a_full_disk_fails_the_case_by_name_and_leaves_no_half_file(
    size: int, stage: str, tmp_path: Path
) -> None:
    """The tiny case's LAMMPS files take about 160 kB, its MCAP and rrd about 135 kB more:
    the disk fills while writing {stage}.
    """
    if not namespaces_allowed():
        pytest.skip("needs a mount namespace of its own (root): LAMMPS writes outside this process")
    config = write_rig(
        tmp_path / "tiny.yaml", tiny_rig(sizes={"diameters": [0.008], "spread": 0.05})
    )
    disk = tmp_path / "small"
    disk.mkdir()
    command = [str(BIN / "virtual_rig"), str(config), "--output", str(disk / "out")]
    result = subprocess.run(
        on_small_disk(command, disk, size),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert result.returncode == 1, result.stdout
    (failure,) = [line for line in result.stderr.splitlines() if "failed" in line]
    assert failure.startswith("virtual_rig: failed: d8mm: "), stage
    # the OS's words, LAMMPS's own error, or rerun's (its file writer stops)
    reasons = ("No space left on device", "LAMMPS failed", "cannot write")
    assert any(reason in failure for reason in reasons), failure
    assert "Traceback" not in result.stderr
    left = [Path(line[len(LEFT) :]) for line in result.stdout.splitlines() if line.startswith(LEFT)]
    assert left  # the case began on that disk
    assert [p for p in left if p.name.endswith(".partial")] == []
    assert disk / "out" / "d8mm.rrd" not in left
    assert disk / "out" / ".virtual_rig.lock" not in left
    assert list(disk.iterdir()) == []  # and the tmpfs was never this machine's


def test_the_command_without_mpi_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """A Python environment of its own (no mpich in it) that sees this one's packages."""
    bare = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True)
    site = next(Path(sys.prefix, "lib").glob("python3*/site-packages"))
    config = write_rig(tmp_path / "tiny.yaml", tiny_rig())
    result = subprocess.run(
        [
            str(bare / "bin" / "python"),
            "-m",
            "pipe_conveyor_monitor.tools.virtual_rig",
            str(config),
        ],
        cwd=tmp_path,
        env=os.environ | {"PYTHONPATH": f"{REPO}:{site}"},  # the checkout is on a .pth
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr == (
        f"virtual_rig: error: the DEM engine is missing: MPI ({bare}/bin/mpirun), libmpi.so.12 "
        f"({bare}/lib); {INSTALL_HINT}\n"
    )
    assert not (tmp_path / "virtual_rig").exists()


def test_a_case_of_weeks_is_refused_before_lammps_unless_confirmed(tmp_path: Path) -> None:
    """A 24 m column of 10 mm spheres over 1000 s of belt: about 964,000 spheres x 3.3 M
    steps. Its cost is printed and refused before anything runs; ``--yes`` would start it.
    """
    document = study_rig()
    document["column"]["height"] = 24.0
    document["time"]["belt"] = 1000.0
    document["patch"] = {"angle": 1.5707963267948966, "bottom": 11.95, "top": 12.05}
    document["sizes"]["diameters"] = [0.010]
    result = virtual_rig(str(write_rig(tmp_path / "deep.yaml", document)), cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.splitlines()
    assert line.startswith(
        f"virtual_rig: error: {tmp_path / 'deep.yaml'}: the sweep would take about "
    )
    assert " days here (d10mm: " in line
    assert line.endswith("particle-steps); run again with --yes to start it")
    assert not (tmp_path / "virtual_rig").exists()


@pytest.mark.parametrize(
    ("name", "said"),
    [("/etc/x", "not a path"), ("../../x", "not a path"), ("", "a plain name of letters")],
)
def test_a_name_is_a_name_never_a_path(tmp_path: Path, name: str, said: str) -> None:
    result = virtual_rig(str(write_rig(tmp_path / "r.yaml", tiny_rig(name=name))), cwd=tmp_path)
    assert result.returncode == 2
    assert said in result.stderr
    assert list(tmp_path.iterdir()) == [tmp_path / "r.yaml"]


def test_a_steady_window_too_short_for_its_samples_is_refused_before_lammps(
    tmp_path: Path,
) -> None:
    document = tiny_rig()
    document["time"] = {**document["time"], "belt": 0.3, "steady_from": 0.2}
    result = virtual_rig(str(write_rig(tmp_path / "r.yaml", document)), cwd=tmp_path)
    assert result.returncode == 2
    assert "time: the steady window (belt - steady_from = 0.1 s) holds 10 samples" in result.stderr
    assert not (tmp_path / "virtual_rig").exists()


@pytest.mark.parametrize(
    "text",
    [
        "name: tiny\nseed: &a [1, 1]\nx: [*a, *a]\n",
        "name: tiny\nseed: " + "[" * 3000 + "]" * 3000 + "\n",
        "# " + "x" * 10_000_000 + "\n",
    ],
    ids=["alias-bomb", "deep", "10-MB"],
)
def test_a_config_built_to_hang_the_reader_is_refused_at_once(tmp_path: Path, text: str) -> None:
    path = tmp_path / "r.yaml"
    path.write_text(text, encoding="utf-8")
    result = virtual_rig(str(path), cwd=tmp_path)
    assert result.returncode == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"virtual_rig: error: cannot read the rig configuration: {path}: ")


def test_the_install_hint_names_the_pinned_engine() -> None:
    pinned = (REPO / "requirements" / "virtual_rig.txt").read_text(encoding="utf-8").split("\n")
    assert [line for line in pinned if "==" in line] == list(ENGINE_PINS)
