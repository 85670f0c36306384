"""colcon build into a scratch workspace, then run the executables the way `ros2 run` finds
them: package prefix from ament_index_python, then lib/pipe_conveyor_monitor/<exe>.
"""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS
from pipe_conveyor_monitor.physics.parameters import ModelParameters

pytestmark = [pytest.mark.process, pytest.mark.slow]

REPO = Path(__file__).parents[1]
PACKAGE = "pipe_conveyor_monitor"
COLCON = Path(sys.executable).parent / "colcon"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("colcon_ws")
    subprocess.run(
        [
            str(COLCON),
            "--log-base",
            "log",
            "build",
            "--base-paths",
            str(REPO),
            "--build-base",
            "build",
            "--install-base",
            "install",
        ],
        cwd=root,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return root


def sourced(workspace: Path, command: str) -> str:
    """Run ``command`` in bash after `source install/setup.bash`; its standard output."""
    script = f"source {shlex.quote(str(workspace / 'install' / 'setup.bash'))} && {command}"
    result = subprocess.run(
        ["bash", "-c", script],
        cwd=workspace,
        check=True,
        capture_output=True,
        text=True,
        timeout=60,
    )
    return result.stdout


def sourced_environment(workspace: Path) -> dict[str, str]:
    lines = sourced(workspace, "env -0").split("\0")
    return dict(line.split("=", 1) for line in lines if "=" in line)


@pytest.fixture(scope="module")
def package_prefix(workspace: Path) -> Path:
    lookup = (
        "from ament_index_python.packages import get_package_prefix; "
        f"print(get_package_prefix({PACKAGE!r}))"
    )
    return Path(
        sourced(workspace, f"{shlex.quote(sys.executable)} -c {shlex.quote(lookup)}").strip()
    )


def executable(prefix: Path, name: str) -> Path:
    return prefix / "lib" / PACKAGE / name


def test_share_holds_package_xml_config_and_the_topic_contract(package_prefix: Path) -> None:
    share = package_prefix / "share" / PACKAGE
    assert (share / "package.xml").is_file()
    assert (share / "config" / "lateral_force_model.yaml").is_file()
    assert (share / "config" / "calibration" / "study_rig_dem.csv").is_file()
    assert (share / "config" / "scenarios" / "oversize_lumps.yaml").is_file()
    assert (share / "msg_schemas" / "topics.yaml").is_file()
    assert (share / "msg_schemas" / "review.schema.json").is_file()
    assert (share / "config" / "scenarios" / "feed_steps.yaml").is_file()
    assert (
        package_prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE
    ).is_file()


def test_the_installed_package_reads_a_rig_file_against_its_installed_schema(
    workspace: Path, package_prefix: Path
) -> None:
    rig = REPO / "config" / "virtual_rig" / "study_rig.yaml"
    code = (
        "from pathlib import Path; "
        "from pipe_conveyor_monitor.virtual_rig import config; "
        f"print(config.__file__); print(config.load_rig_config(Path({str(rig)!r})).name)"
    )
    module, name = sourced(
        workspace, f"{shlex.quote(sys.executable)} -c {shlex.quote(code)}"
    ).split()
    assert Path(module).is_relative_to(package_prefix)
    assert name == "study_rig"


@pytest.mark.parametrize(
    "name",
    [
        "lateral_force_model",
        "strain_sensor",
        "supervisor",
        "plant_feed",
        "monitor",
        "calibrate",
        "review",
        "replay",
    ],
)
def test_every_console_script_is_where_ros2_run_looks(package_prefix: Path, name: str) -> None:
    assert os.access(executable(package_prefix, name), os.X_OK)


@contextlib.contextmanager
def installed_node(
    workspace: Path, package_prefix: Path, name: str, *ros_args: str
) -> Iterator[subprocess.Popen[str]]:
    """The installed executable ``name`` running in ``/colcon_check`` with ``ros_args``."""
    process = subprocess.Popen(
        [
            str(executable(package_prefix, name)),
            "--ros-args",
            "-r",
            "__ns:=/colcon_check",
            *ros_args,
        ],
        cwd=workspace,
        env=sourced_environment(workspace)
        | {
            "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        },
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        yield process
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)


def stop_with_sigint(process: subprocess.Popen[str]) -> None:
    """SIGINT, as Ctrl-C; the node must exit 0 without a traceback."""
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=15)
    assert process.returncode == 0, output
    assert "Traceback" not in output


@pytest.fixture
def running_model(workspace: Path, package_prefix: Path) -> Iterator[subprocess.Popen[str]]:
    share = package_prefix / "share" / PACKAGE
    config = str(share / "config" / "lateral_force_model.yaml")
    with installed_node(
        workspace, package_prefix, "lateral_force_model", "--params-file", config
    ) as process:
        yield process


def test_the_installed_node_runs_with_ros_args_and_stops_cleanly_on_sigint(
    running_model: subprocess.Popen[str], ros: RosHarness
) -> None:
    observer = ros.node("install_observer")
    ros.spin_until(
        lambda: (
            ("lateral_force_model", "/colcon_check") in observer.get_node_names_and_namespaces()
        ),
        awaiting="the installed node to join the graph as /colcon_check/lateral_force_model",
        timeout_s=30.0,
    )

    def publications() -> dict[str, list[str]]:
        return dict(
            observer.get_publisher_names_and_types_by_node("lateral_force_model", "/colcon_check")
        )

    ros.spin_until(
        lambda: (
            publications().get("/colcon_check/model/lateral_force")
            == ["geometry_msgs/msg/WrenchStamped"]
        ),
        awaiting="the installed node to advertise /colcon_check/model/lateral_force",
    )
    stop_with_sigint(running_model)


def test_the_installed_strain_sensor_measures_the_installed_scenario_across_processes(
    workspace: Path, package_prefix: Path, ros: RosHarness
) -> None:
    share = package_prefix / "share" / PACKAGE
    observer = ros.node("install_observer", namespace="/colcon_check")
    forces: list[WrenchStamped] = []
    observer.create_subscription(WrenchStamped, "belt/lateral_force", forces.append, SENSOR_QOS)
    with installed_node(
        workspace,
        package_prefix,
        "strain_sensor",
        "--params-file",
        str(share / "config" / "strain_sensor.yaml"),
        "-p",
        f"simulated.scenario:={share / 'config' / 'scenarios' / 'oversize_lumps.yaml'}",
    ) as process:
        ros.spin_until(
            lambda: len(forces) >= 10, awaiting="forces from the installed node", timeout_s=30.0
        )
        # an empty belt (no feed) reads the simulated gauge's untared zero offset: 3e-5 x 1e5 N
        assert forces[-1].wrench.force.x == pytest.approx(3.0, abs=0.5)
        assert forces[-1].header.frame_id == "gauge_0"
        stop_with_sigint(process)


def test_the_installed_calibrate_fits_the_installed_table(
    workspace: Path, package_prefix: Path
) -> None:
    table = package_prefix / "share" / PACKAGE / "config" / "calibration" / "study_rig_dem.csv"
    calibrate = executable(package_prefix, "calibrate")
    command = f"{shlex.quote(str(calibrate))} {shlex.quote(str(table))} --json"
    report = json.loads(sourced(workspace, command))
    shipped = ModelParameters().fractal_dimension  # the model ships with this table's fit
    assert report["fractal_dimension"]["value"] == pytest.approx(shipped, abs=1e-5)
