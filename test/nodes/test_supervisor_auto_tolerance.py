"""``prediction_tolerance: auto`` between the real nodes: the lateral_force_model publishes a
measurement's interval from its calibration, and the supervisor's relative rule takes it as
its tolerance; a deliberately noisy calibration gives a wider one, by what its interval
says.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from model_probe import ModelProbe, values
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.settings import settings_from
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import FitUncertainty
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.tools.calibrate import main as calibrate
from pipe_conveyor_monitor.tools.parameters_file import read_node_parameters

pytestmark = pytest.mark.ros

REPO = Path(__file__).parents[2]
SHIPPED = REPO / "config" / "lateral_force_model.yaml"
SIZE_M, FLOW_KG_S = 0.03, 40.0


def noisy_calibration(directory: Path, noise: float) -> Path:
    """The parameters ``calibrate --output`` writes from 12 rows of the model's own forces,
    each off by a seeded relative ``noise``.
    """
    chosen = np.random.default_rng(20261225)
    model = LateralForceModel(ModelParameters())
    rows = [
        (size, flow, float(model.predict(size, flow, 2.0)) * (1 + noise * chosen.standard_normal()))
        for size in (0.01, 0.02, 0.03, 0.04, 0.05, 0.06)
        for flow in (40.0, 80.0)
    ]
    table = directory / "noisy.csv"
    table.write_text(
        "particle_size_m,mass_flow_kg_s,lateral_force_n\n"
        + "".join(f"{d},{q},{f:.6f}\n" for d, q, f in rows),
        encoding="utf-8",
    )
    output = directory / "noisy.yaml"
    assert calibrate([str(table), "--params-file", str(SHIPPED), "--output", str(output)]) == 0
    return output


def tolerance_in_use(ros: RosHarness, calibration: Path, namespace: str) -> str:
    """The relative rule's tolerance the supervisor reports with the model on
    ``calibration``, fed 30 mm at 40 kg/s.
    """
    statuses: list[DiagnosticStatus] = []
    probe = ModelProbe(ros, namespace)
    probe.node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    arguments = ["--ros-args", "--params-file", str(calibration), "-r", f"__ns:={namespace}"]
    ros.add(LateralForceModelNode(context=ros.context, cli_args=arguments))
    overrides: list[Parameter[Any]] = [
        Parameter("prediction_tolerance", value="auto"),
        Parameter("recording.enabled", value=False),
        Parameter("diagnostic_period", value=0.1),
    ]
    ros.add(
        SupervisorNode(
            context=ros.context,
            parameter_overrides=overrides,
            cli_args=["--ros-args", "-r", f"__ns:={namespace}"],
        )
    )
    name = f"{namespace}/supervisor: overload"

    def reported() -> str | None:
        probe.feed(size=SIZE_M, flow=FLOW_KG_S)
        shown = [values(s)["prediction_tolerance"] for s in statuses if s.name == name]
        return next((t for t in reversed(shown) if "interval)" in t), None)

    ros.spin_until(lambda: reported() is not None, awaiting="the tolerance from the interval")
    tolerance = reported()
    assert tolerance is not None
    return tolerance


def measurement_share(calibration: Path) -> float:
    written = read_node_parameters(calibration)["uncertainty"]
    uncertainty = settings_from(
        FitUncertainty, {f"uncertainty.{k}": v for k, v in written.items()}, "uncertainty."
    )
    return float(uncertainty.measurement_half_width(SIZE_M, ModelParameters().inner_diameter))


def test_a_noisy_calibration_widens_the_tolerance_by_what_its_interval_says(
    ros: RosHarness, tmp_path: Path
) -> None:
    noisy = noisy_calibration(tmp_path, noise=0.15)
    shipped_share, noisy_share = measurement_share(SHIPPED), measurement_share(noisy)
    assert noisy_share > 2 * shipped_share
    assert tolerance_in_use(ros, SHIPPED, "/shipped") == (
        f"auto: {shipped_share:.3g} (a measurement's 95 % interval)"
    )
    assert tolerance_in_use(ros, noisy, "/noisy") == (
        f"auto: {noisy_share:.3g} (a measurement's 95 % interval)"
    )
