"""The parameters files in config/: each names only parameters its node declares, with values
the node takes as they are written; the defaults files hold every parameter at its default.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from rclpy.node import Node
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.config_files import flattened
from pipe_conveyor_monitor.core.settings import settings_from
from pipe_conveyor_monitor.detection.roller_band import FeedPoint, RollerBand
from pipe_conveyor_monitor.fieldbus.alarm_registers import FIRST_GAUGE_ADDRESS, GAUGE_STRIDE
from pipe_conveyor_monitor.nodes.lateral_force_model import PARAMETERS as MODEL_NODE_PARAMETERS
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import (
    PLANT_FEED_PARAMETERS,
    PlantFeedNode,
    PlantFeedNodeSettings,
)
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import (
    STRAIN_SENSOR_PARAMETERS,
    StrainSensorSettings,
)
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.nodes.supervisor_parameters import (
    SUPERVISOR_PARAMETERS,
    SupervisorSettings,
)

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).parents[2] / "config"


DECLARED: dict[str, dict[str, Any]] = {
    "strain_sensor": {name: p.default for name, p in STRAIN_SENSOR_PARAMETERS.items()},
    "lateral_force_model": {name: p.default for name, p in MODEL_NODE_PARAMETERS.items()},
    "supervisor": {name: p.default for name, p in SUPERVISOR_PARAMETERS.items()},
    "plant_feed": {name: p.default for name, p in PLANT_FEED_PARAMETERS.items()},
}
NODES: dict[str, Callable[..., Node]] = {
    "strain_sensor": StrainSensorNode,
    "lateral_force_model": LateralForceModelNode,
    "supervisor": SupervisorNode,
    "plant_feed": PlantFeedNode,
}
SHIPPED = {
    "strain_sensor.yaml": "strain_sensor",
    "strain_sensor_six_gauges.yaml": "strain_sensor",
    "lateral_force_model.yaml": "lateral_force_model",
    "supervisor.yaml": "supervisor",
    "plant_feed.yaml": "plant_feed",
    "plant_feed_station_3.yaml": "plant_feed",
    "supervisor_station_3.yaml": "supervisor",
    "lateral_force_model_station_3.yaml": "lateral_force_model",
}
DEFAULTS_FILES = (
    "strain_sensor.yaml",
    "lateral_force_model.yaml",
    "supervisor.yaml",
    "plant_feed.yaml",
)
STARTS = sorted(set(SHIPPED) - {"plant_feed.yaml"})
"""The files a node starts with (plant_feed's defaults publish nothing: refused at start)."""


def written(file_name: str) -> dict[str, Any]:
    """The parameters the file itself sets, by ROS name."""
    document = yaml.safe_load((CONFIG / file_name).read_text(encoding="utf-8"))
    (key,) = document
    assert key == f"/**/{SHIPPED[file_name]}", "a file applies to its node in any namespace"
    return flattened(document[key]["ros__parameters"])


SUITE_FILES = {
    "simulated_station.yaml": ("strain_sensor", "supervisor"),
    "simulated_station_band.yaml": ("strain_sensor", "supervisor"),
}
"""Files with a section for each of several nodes (the demo's, for monitor --params-file)."""


def sections(file_name: str) -> dict[str, dict[str, Any]]:
    """Each node's parameters in a file of several sections, by node."""
    document = yaml.safe_load((CONFIG / file_name).read_text(encoding="utf-8"))
    assert set(document) == {f"/**/{node}" for node in SUITE_FILES[file_name]}
    return {
        key.removeprefix("/**/"): flattened(section["ros__parameters"])
        for key, section in document.items()
    }


def test_every_parameters_file_in_config_is_checked_here() -> None:
    assert {p.name for p in CONFIG.glob("*.yaml")} == set(SHIPPED) | set(SUITE_FILES)


@pytest.mark.parametrize("file_name", sorted(SUITE_FILES))
def test_a_suite_file_names_only_parameters_its_nodes_declare(file_name: str) -> None:
    for node, parameters in sections(file_name).items():
        assert set(parameters) - set(DECLARED[node]) == set(), node
        settings_from(
            StrainSensorSettings if node == "strain_sensor" else SupervisorSettings,
            DECLARED[node] | parameters,
        )


def test_the_simulated_station_is_tared_and_read_as_its_supervisors_station() -> None:
    """Each gauge's strain offset is the simulated zero plus its forming force over its
    gain (tared with the belt empty), and the supervisor reads the same six as a ring.
    """
    parameters = sections("simulated_station.yaml")
    sensor, supervisor = parameters["strain_sensor"], parameters["supervisor"]
    zero = DECLARED["strain_sensor"]["simulated.zero_offset"]
    tared = [
        zero + force / gain
        for force, gain in zip(
            sensor["simulated.forming_forces"], sensor["force_gains"], strict=True
        )
    ]
    assert sensor["strain_offsets"] == pytest.approx(tared)
    assert supervisor["station.gauges"] == supervisor["gauges"] == sensor["gauges"]


def test_the_station_band_file_is_the_simulated_station_with_its_learned_band() -> None:
    """What `make station-band` writes: the station's file, every value kept, with a band
    for its six rollers that holds at the demo's feed (300 t/h at 2 m/s: fill ratio 0.707).
    """
    station, learned = sections("simulated_station.yaml"), sections("simulated_station_band.yaml")
    assert learned["strain_sensor"] == station["strain_sensor"]
    band_names = {n for n in learned["supervisor"] if n.startswith("station.band.")}
    unbanded = {n: v for n, v in learned["supervisor"].items() if n not in band_names}
    assert unbanded == {n: v for n, v in station["supervisor"].items() if n in unbanded}
    assert set(station["supervisor"]) <= set(unbanded)  # nothing of the station's lost
    settings = settings_from(SupervisorSettings, DECLARED["supervisor"] | learned["supervisor"])
    band = RollerBand.from_settings(settings.station.band, 6)
    assert band is not None
    assert band.outside(FeedPoint(0.707)) == ""


@pytest.mark.parametrize("file_name", sorted(SHIPPED))
def test_a_file_names_only_parameters_its_node_declares(file_name: str) -> None:
    unknown = set(written(file_name)) - set(DECLARED[SHIPPED[file_name]])
    assert not unknown


@pytest.mark.parametrize("file_name", DEFAULTS_FILES)
def test_a_defaults_file_holds_every_parameter_at_its_default(file_name: str) -> None:
    assert written(file_name) == DECLARED[SHIPPED[file_name]]


@pytest.mark.parametrize("file_name", STARTS)
def test_the_node_starts_with_the_file_and_holds_its_values(
    ros: RosHarness, file_name: str, tmp_path: Path
) -> None:
    values = written(file_name)
    node_name = SHIPPED[file_name]
    cli_args = ["--ros-args", "--params-file", str(CONFIG / file_name)]
    if node_name == "supervisor":  # nothing of this test's in the checkout
        cli_args += ["-p", f"recording.directory:={tmp_path}"]
        values["recording.directory"] = str(tmp_path)
    node = ros.add(NODES[node_name](context=ros.context, cli_args=cli_args))
    held = {name: node.get_parameter(name).value for name in values}
    assert held == values


@pytest.mark.parametrize("file_name", ["strain_sensor.yaml", "strain_sensor_six_gauges.yaml"])
def test_a_strain_sensor_file_makes_the_studys_20_hz_chain_for_every_gauge(file_name: str) -> None:
    values = DECLARED["strain_sensor"] | written(file_name)
    declared = settings_from(StrainSensorSettings, values)
    settings = declared.chain_settings(declared.sample_rate)
    assert settings.low_pass.cutoff_hz == 20.0
    assert len(declared.calibration().gains) == len(values["gauges"])


def test_the_six_gauge_station_reads_one_float_per_gauge_in_one_request() -> None:
    values = DECLARED["strain_sensor"] | written("strain_sensor_six_gauges.yaml")
    settings = settings_from(StrainSensorSettings, values).modbus_settings()
    assert len(values["gauges"]) == 6
    assert settings.registers.data_type.value == "float32"
    assert (settings.registers.start, settings.registers.count) == (0, 12)


def test_the_station_feed_reads_the_belt_scale_and_drive_and_fixes_the_size() -> None:
    settings = settings_from(
        PlantFeedNodeSettings, DECLARED["plant_feed"] | written("plant_feed_station_3.yaml")
    ).plant_feed_settings()
    described = [settings.describe(c) for c in settings.channels]
    assert described == [
        "parameter particle_size.value",
        "modbus 127.0.0.1:502 unit 1 holding register 100 (uint16 x 0.1 t/h)",
        "modbus 127.0.0.1:502 unit 1 holding register 101 (uint16 x 0.01 m/s)",
    ]


def test_the_station_supervisor_serves_the_six_gauges_in_the_registers_it_names() -> None:
    supervisor = written("supervisor_station_3.yaml")
    assert supervisor["gauges"] == written("strain_sensor_six_gauges.yaml")["gauges"]
    assert supervisor["alarm_server.enabled"] is True
    last_register = FIRST_GAUGE_ADDRESS + len(supervisor["gauges"]) * GAUGE_STRIDE - 1
    assert "registers 0-127" in (CONFIG / "supervisor_station_3.yaml").read_text("utf-8")
    assert last_register == 127


def test_the_station_files_one_after_the_other_are_one_plant_file() -> None:
    files = [
        "strain_sensor_six_gauges.yaml",
        "plant_feed_station_3.yaml",
        "supervisor_station_3.yaml",
    ]
    joined = "".join((CONFIG / name).read_text("utf-8") for name in files)
    sections = yaml.safe_load(joined)
    assert sections == {
        key: value
        for name in files
        for key, value in yaml.safe_load((CONFIG / name).read_text("utf-8")).items()
    }
    assert sorted(sections) == ["/**/plant_feed", "/**/strain_sensor", "/**/supervisor"]
