"""What a hand-edited parameters file, ``-p`` and ``ros2 param set`` may send: whole numbers
are taken for doubles by every route; anything else a node cannot use is one line naming
the program, parameter, value and reason, exit status 2, and no traceback.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.process import run_node
from pipe_conveyor_monitor.nodes.site import SiteNode
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.tools import monitor

pytestmark = pytest.mark.ros

NODES: dict[str, Callable[..., Node]] = {
    "supervisor": SupervisorNode,
    "strain_sensor": StrainSensorNode,
    "lateral_force_model": LateralForceModelNode,
    "site": SiteNode,
}


def parameters_file(path: Path, node: str, parameters: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": parameters}}), "utf-8")
    return path


def refusal(capsys: pytest.CaptureFixture[str], node: str, *ros_args: str) -> str:
    """The one line ``node`` prints when it cannot start (exit status 2)."""
    assert run_node(NODES[node], node, [node, "--ros-args", *ros_args]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"{node}: error: ")
    return line


@pytest.mark.parametrize(
    ("node", "parameters", "message"),
    [
        ("supervisor", {"rerun": {"mode": "bogus"}}, "rerun.mode = 'bogus': must be one of none,"),
        ("supervisor", {"absolute_limit": "high"}, "absolute_limit = 'high': expects a number"),
        (
            "supervisor",
            {"alarm_server": {"enabled": True, "address": "plc.local"}},
            "alarm_server.address = 'plc.local' is not an IP address (one of this machine's",
        ),
        (
            "strain_sensor",
            {"cutof_frequency": 20.0},
            "unknown parameter 'cutof_frequency' (did you mean 'cutoff_frequency'?)",
        ),
        (
            "lateral_force_model",
            {"fractal_dimention": 2.5},
            "unknown parameter 'fractal_dimention' (did you mean 'fractal_dimension'?)",
        ),
        (
            "site",
            {"opcua": {"enabled": True, "address": "scada.local"}},
            "opcua.address = 'scada.local' is not an IP address (one of this machine's",
        ),
        (
            "site",
            {"opcua": {"enabled": True, "certificate": "/etc/site.der"}},
            "opcua.certificate and private_key go together",
        ),
        (
            "site",
            {"alarm_server": {"enabled": True, "address": "plc.local"}},
            "alarm_server.address = 'plc.local' is not an IP address",
        ),
        (
            "strain_sensor",
            {"simulated": {"forming_forces": ["heavy"]}},
            "simulated.forming_forces = ['heavy']: holds 'heavy': each entry must be a number",
        ),
        (
            "supervisor",
            {
                "gauges": ["a", "b", "c"],
                "station": {
                    "name": "s",
                    "gauges": ["a", "b", "c"],
                    "band": {"terms": ["constant"], "coefficients": [1.0, 1.0]},
                },
            },
            "station: 2 coefficients and 0 design numbers for 3 rollers on 1 terms (3 and 1)",
        ),
        (
            "supervisor",
            {"station": {"band": {"terms": ["speed"]}}},
            "station.band.terms = ['speed']: holds 'speed': each entry must be one of constant,",
        ),
        (
            "supervisor",
            {"prediction_tolerance": "automatic"},
            "prediction_tolerance = 'automatic': must be a number or auto",
        ),
        (
            "supervisor",
            {"prediction_tolerance": True},
            "prediction_tolerance = True: must be a number or auto",
        ),
        (
            "supervisor",
            {"prediction_tolerance": 11},
            "prediction_tolerance = 11.0: must lie in [0, 10]",
        ),
        ("strain_sensor", {"gauges": []}, "gauges = []: must name at least 1 entry"),
        ("strain_sensor", {"gauges": ["g", "g"]}, "gauges = ['g', 'g']: repeats g"),
        ("strain_sensor", {"filter_order": 4.5}, "filter_order = 4.5: expects a whole number"),
        (
            "lateral_force_model",
            {"filling_height": 1000},
            "filling_height = 1000.0: must lie in [0.01, 100] m",
        ),
    ],
)
def test_a_value_the_node_cannot_use_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    node: str,
    parameters: dict[str, Any],
    message: str,
) -> None:
    path = parameters_file(tmp_path / "plant.yaml", node, parameters)
    assert message in refusal(capsys, node, "--params-file", str(path))


def test_a_bad_file_or_argument_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    broken = tmp_path / "broken.yaml"
    broken.write_text("/**/supervisor:\n  ros__parameters:\n    a: 1\n     b: 2\n", "utf-8")
    line = refusal(capsys, "supervisor", "--params-file", str(broken))
    assert "broken.yaml: line 4, column 7: mapping values are not allowed here" in line
    line = refusal(capsys, "supervisor", "--params-file", str(tmp_path / "absent.yaml"))
    assert "absent.yaml: cannot read: No such file or directory" in line
    line = refusal(capsys, "supervisor", "-p", "absolute_limit:=-1.0")
    assert "absolute_limit = -1.0: must lie in [0, 1000000] N" in line


def test_the_monitor_names_the_node_a_value_belongs_to(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = parameters_file(tmp_path / "plant.yaml", "strain_sensor", {"cutof_frequency": 20.0})
    assert monitor.main(["--params-file", str(path), "--output", str(tmp_path)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line == (
        "monitor: error: strain_sensor: unknown parameter 'cutof_frequency' "
        "(did you mean 'cutoff_frequency'?)"
    )


WHOLE_NUMBERS: dict[str, dict[str, Any]] = {
    "supervisor": {"absolute_limit": 100, "debounce": 1},
    "lateral_force_model": {"bulk_density": 1200, "belt_speed": 2},
    "strain_sensor": {"sample_rate": 1000, "publish_rate": 50, "force_gains": [100000]},
}


@pytest.mark.parametrize("node", sorted(WHOLE_NUMBERS))
@pytest.mark.parametrize("route", ["file", "-p"])
def test_whole_numbers_are_taken_for_doubles_from_a_file_and_from_p(
    ros: RosHarness, tmp_path: Path, node: str, route: str
) -> None:
    given = WHOLE_NUMBERS[node]
    if route == "file":
        cli_args = ["--params-file", str(parameters_file(tmp_path / "plant.yaml", node, given))]
    else:
        cli_args = [arg for name, value in given.items() for arg in ("-p", f"{name}:={value}")]
    recording = [Parameter("recording.directory", value=str(tmp_path))]
    started = ros.add(
        NODES[node](
            context=ros.context,
            cli_args=["--ros-args", *cli_args],
            parameter_overrides=recording if node == "supervisor" else [],
        )
    )
    for name, value in given.items():
        held = started.get_parameter(name)
        assert held.type_ in (Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY)
        assert (list(held.value) if isinstance(value, list) else held.value) == value


def test_ros2_param_set_takes_a_whole_number_for_a_double(ros: RosHarness, tmp_path: Path) -> None:
    ros.add(StrainSensorNode(context=ros.context))
    client = AsyncParameterClient(ros.node("operator"), "/strain_sensor")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")
    future = client.set_parameters([Parameter("publish_rate", value=50)])
    ros.spin_until(future.done, awaiting="the answer")
    result = future.result()
    assert result is not None
    assert result.results[0].successful, result.results[0].reason
    values = client.get_parameters(["publish_rate"])
    ros.spin_until(values.done, awaiting="the value")
    answer = values.result()
    assert answer is not None
    assert answer.values[0].double_value == 50.0


def test_the_prediction_tolerance_is_a_number_or_auto_by_every_route(ros: RosHarness) -> None:
    supervisor = SupervisorNode(context=ros.context)
    ros.add(supervisor)
    client = AsyncParameterClient(ros.node("operator"), "/supervisor")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")

    def set_to(value: object) -> tuple[bool, str]:
        future = client.set_parameters([Parameter("prediction_tolerance", value=value)])
        ros.spin_until(future.done, awaiting="the answer")
        result = future.result()
        assert result is not None
        return result.results[0].successful, result.results[0].reason

    assert set_to("auto") == (True, "")
    assert supervisor.get_parameter("prediction_tolerance").value == "auto"
    assert supervisor.settings().detection.prediction_tolerance == "auto"
    assert set_to(1) == (True, "")
    assert supervisor.get_parameter("prediction_tolerance").value == 1.0
    refused, reason = set_to("sometimes")
    assert not refused
    assert "prediction_tolerance: must be a number or auto" in reason
    assert supervisor.get_parameter("prediction_tolerance").value == 1.0
