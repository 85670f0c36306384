"""Every file a person writes for the suite, as a tired or hostile person might write it: a
file 3000 levels deep, /dev/zero, a FIFO, a key given twice (the second switching the limit
off), a NUL, ``!!binary``, an alias bomb, empty lists where entries are needed, a gauge named
``''``. Each is one line naming the file or parameter, exit status 2, for every command that
reads that kind of file, never a traceback or a hang; the supervisor's learn-the-gauges
mode (``gauges: []``) is reachable from a file and from ``-p``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.process import run_node
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.tools import calibrate, monitor, virtual_rig

pytestmark = pytest.mark.process

NODES: dict[str, Callable[..., Node]] = {
    "strain_sensor": StrainSensorNode,
    "lateral_force_model": LateralForceModelNode,
    "plant_feed": PlantFeedNode,
    "supervisor": SupervisorNode,
}
BIN = Path(sys.prefix) / "bin"
REPO = Path(__file__).parents[2]
SCENARIO = REPO / "config" / "scenarios" / "oversize_lumps.yaml"
STUDY_CSV = REPO / "config" / "calibration" / "study_rig_dem.csv"
HEAD = "/**:\n  ros__parameters:\n"


def file_of(text: str) -> Callable[[Path], Path]:
    def make(path: Path) -> Path:
        path.write_text(text, encoding="utf-8")
        return path

    return make


def fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def dev_zero(path: Path) -> Path:
    path.symlink_to("/dev/zero")
    return path


BAD_FILES: dict[str, tuple[Callable[[Path], Path], str]] = {
    "3000 levels of lists": (
        file_of(HEAD + "    gauges: " + "[" * 3000 + "]" * 3000 + "\n"),
        "nested deeper than 32 levels",
    ),
    "3000 levels of flow maps": (
        file_of(HEAD + "    x: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n"),
        "nested deeper than 32 levels",
    ),
    "a symlink to /dev/zero": (dev_zero, "not a regular file"),
    "a FIFO": (fifo, "not a regular file"),
    "a key given twice": (
        file_of(HEAD + "    debounce: 0.1\n    debounce: 100.0\n"),
        "line 4, column 5: the key 'debounce' is given twice",
    ),
    "a NUL in a string": (
        file_of(HEAD + '    hardware_id: "belt\\0-7"\n'),
        "line 3, column 18: a string holding a NUL character",
    ),
    "!!binary": (
        file_of(HEAD + "    hardware_id: !!binary YmVsdA==\n"),
        "the tag tag:yaml.org,2002:binary is not accepted",
    ),
    "an alias bomb": (
        file_of(HEAD + "    a: &a [1, 1]\n    b: &b [*a, *a]\n    c: [*b, *b]\n"),
        "aliases are not accepted",
    ),
    "2 MB": (file_of(HEAD + "    # " + "x" * 2_000_000 + "\n"), "over the 1048576 allowed"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_every_rule_is_one_named_error(tmp_path: Path, case: str) -> None:
    make, said = BAD_FILES[case]
    path = make(tmp_path / "plant.yaml")
    with pytest.raises(ConfigFileError) as refused:
        load_yaml(path)
    assert str(refused.value).startswith(f"{path}: ")
    assert said in str(refused.value)


def test_what_a_person_writes_is_read_as_rcl_reads_it(tmp_path: Path) -> None:
    """A date stays text, 1e6 is a number (rcl's parameter parser takes it for a double)."""
    path = file_of(HEAD + "    gauges: [gauge_0]\n    started: 2026-12-18\n    limit: 1e6\n")(
        tmp_path / "ok.yaml"
    )
    assert load_yaml(path) == {
        "/**": {"ros__parameters": {"gauges": ["gauge_0"], "started": "2026-12-18", "limit": 1e6}}
    }


def one_line(capsys: pytest.CaptureFixture[str], status: int, program: str) -> str:
    assert status == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    (line,) = captured.err.splitlines()
    assert line.startswith(f"{program}: error: ")
    return line


@pytest.mark.parametrize("case", list(BAD_FILES))
@pytest.mark.parametrize("program", [*NODES, "monitor", "calibrate"])
def test_every_command_that_reads_a_parameters_file_refuses_it_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str, program: str
) -> None:
    make, said = BAD_FILES[case]
    path = make(tmp_path / "plant.yaml")
    if program in NODES:
        status = run_node(
            NODES[program], program, [program, "--ros-args", "--params-file", str(path)]
        )
    elif program == "monitor":
        status = monitor.main(["--scenario", str(SCENARIO), "--params-file", str(path)])
    else:
        status = calibrate.main(["--params-file", str(path), str(STUDY_CSV)])
    line = one_line(capsys, status, program)
    assert said in line
    assert str(path) in line


def test_a_scenario_file_is_read_by_the_same_rules(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for case in ("a FIFO", "3000 levels of lists", "a key given twice"):
        make, _ = BAD_FILES[case]
        path = make(tmp_path / f"{len(case)}.yaml")
        line = one_line(capsys, monitor.main(["--scenario", str(path)]), "monitor")
        assert str(path) in line


def test_a_fifo_given_to_the_installed_command_never_blocks_it(tmp_path: Path) -> None:
    """Before, the open of a FIFO blocked for good and the first SIGTERM was ignored."""
    path = fifo(tmp_path / "plant.yaml")
    started = time.monotonic()
    process = subprocess.Popen(
        [str(BIN / "supervisor"), "--ros-args", "--params-file", str(path)],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _, err = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGTERM)
        process.communicate(timeout=10)
        raise
    assert process.returncode == 2, err
    assert err.strip().endswith(f"{path}: not a regular file")
    print(f"\n  refused in {time.monotonic() - started:.2f} s")


@pytest.mark.parametrize(
    ("program", "arguments", "said"),
    [
        ("strain_sensor", ["-p", "force_gains:=[]"], "force_gains = []: must name at least 1"),
        ("strain_sensor", ["-p", "strain_offsets:=[]"], "strain_offsets = []: must name at least"),
        ("strain_sensor", ["-p", "modbus.addresses:=[]"], "modbus.addresses = []: must name"),
        ("strain_sensor", ["-p", "modbus.scales:=[]"], "modbus.scales = []: must name at least"),
        ("strain_sensor", ["-p", "tdms.channels:=[]"], "tdms.channels = []: must name at least"),
        ("supervisor", ["-p", "gauges:=['']"], "gauges = ['']: holds '': each entry must be"),
        ("supervisor", ["-p", "gauges:=['a\tb']"], "each entry must be printable text"),
        ("supervisor", ["-p", "absolute_limit:="], "absolute_limit"),
    ],
)
def test_an_empty_or_unprintable_list_entry_is_refused_by_name(
    capsys: pytest.CaptureFixture[str], program: str, arguments: list[str], said: str
) -> None:
    status = run_node(NODES[program], program, [program, "--ros-args", *arguments])
    assert said in one_line(capsys, status, program)


@pytest.mark.parametrize("route", ["file", "-p"])
def test_the_supervisor_learns_its_gauges_when_given_an_empty_list(
    tmp_path: Path, route: str
) -> None:
    learn = file_of(HEAD + "    gauges: []\n")(tmp_path / "learn.yaml")
    arguments = ["--params-file", str(learn)] if route == "file" else ["-p", "gauges:=[]"]
    context = Context()
    rclpy.init(
        args=["supervisor", "--ros-args", *arguments, "-p", "recording.enabled:=false"],
        context=context,
    )
    try:
        node = SupervisorNode(context=context)
        assert list(node.get_parameter("gauges").value) == []
        assert node._detector.screen.learning  # what the node made of it
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize("make", [fifo, dev_zero], ids=["fifo", "dev-zero"])
def test_a_rig_configuration_and_a_calibration_table_are_read_by_the_same_rules(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: Callable[[Path], Path]
) -> None:
    rig = make(tmp_path / "rig.yaml")
    assert virtual_rig.main([str(rig)]) == 2
    assert capsys.readouterr().err.strip().endswith(f"{rig}: not a regular file")
    table = make(tmp_path / "table.csv")
    line = one_line(capsys, calibrate.main([str(table)]), "calibrate")
    assert line.endswith(f"{table}: not a regular file")


def test_a_number_in_exponent_form_is_a_number_in_every_file(tmp_path: Path) -> None:
    """As YAML 1.2 and rcl's parameter parser read it (PyYAML alone would give '1e-3'):
    scenarios, rig configurations and parameters files agree on what 1e-3 is.
    """
    path = tmp_path / "numbers.yaml"
    path.write_text("small: 1e-3\nlarge: 1.98e9\nplain: 2\ndate: 2026-12-18\n", encoding="utf-8")
    assert load_yaml(path) == {"small": 0.001, "large": 1.98e9, "plain": 2, "date": "2026-12-18"}
