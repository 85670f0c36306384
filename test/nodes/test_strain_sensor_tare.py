"""The tare outlives the node: ~/tare keeps it in state_directory, a new node loads it; a
node without a usable tare says "not tared" on its gauges' status, so an untared force is
never silent; a tare that cannot be kept is applied, answered as a failure and reported.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from sensor_probe import SensorProbe

from pipe_conveyor_monitor.acquisition.tare_store import read_tare
from pipe_conveyor_monitor.core.levels import Level

pytestmark = pytest.mark.ros

ZERO_OFFSET = 3.0e-5  # the simulated rig's unloaded strain
TARE_WINDOW = Parameter("tare_window", value=0.3)


def values(status: object) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}  # type: ignore[attr-defined]


def test_a_tare_is_kept_and_loaded_by_the_next_node(ros: RosHarness, tmp_path: Path) -> None:
    state = tmp_path / "state"
    probe = SensorProbe(ros)
    sensor = probe.start(TARE_WINDOW, Parameter("state_directory", value=str(state)))
    untared = probe.wait_for_status("gauge_0", Level.WARN, "not tared")
    assert values(untared)["zero"] == "none"
    probe.wait_for_force_stamps(0.5)
    response = probe.tare()
    assert response.success, response.message

    kept = read_tare(state / "tare_strain_sensor.yaml")
    assert kept is not None
    assert kept.gauges == ("gauge_0",)
    np.testing.assert_allclose(kept.offsets, [ZERO_OFFSET], rtol=0.01)
    assert 0.0 < kept.deviations[0] < 5e-6
    assert kept.samples == 30  # 0.3 s at 100 Hz
    tared = probe.wait_for_status("gauge_0", Level.OK)
    assert values(tared)["zero"].startswith(f"tared {kept.time_utc} (30 samples")

    ros.executor.remove_node(sensor)
    sensor.destroy_node()
    again = SensorProbe(ros)
    restarted = again.start(TARE_WINDOW, Parameter("state_directory", value=str(state)))
    assert restarted.get_parameter("strain_offsets").value == list(kept.offsets)
    loaded = again.wait_for_status("gauge_0", Level.OK)
    assert (
        values(loaded)["zero"] == f"{kept.describe()}, kept in {state / 'tare_strain_sensor.yaml'}"
    )
    again.wait_for_force_stamps(0.3)
    assert abs(again.forces[-1].wrench.force.x) < 0.3  # N: zeroed, as before the restart


@pytest.mark.parametrize(
    ("content", "said"),
    [
        ("offsets: [", "line 1, column 11: expected the node content"),
        ("gauges: [gauge_0]\noffsets: [3.0e-5]\n", "no 'deviations' entry"),
        (
            yaml.safe_dump(
                {
                    "gauges": ["gauge_0", "gauge_1"],
                    "offsets": [0.0, 0.0],
                    "deviations": [0.0, 0.0],
                    "samples": 10,
                    "time_utc": "2026-12-14T05:00:00Z",
                }
            ),
            "holds a tare of gauges ['gauge_0', 'gauge_1'], not of ['gauge_0']",
        ),
        (
            "gauges: [gauge_0]\noffsets: [.nan]\ndeviations: [0.0]\nsamples: 1\ntime_utc: x\n",
            "must be finite",
        ),
    ],
    ids=["not-yaml", "incomplete", "other-gauges", "not-finite"],
)
def test_a_kept_tare_it_cannot_use_leaves_the_node_up_and_not_tared(
    ros: RosHarness, tmp_path: Path, content: str, said: str
) -> None:
    (tmp_path / "state").mkdir()
    (tmp_path / "state" / "tare_strain_sensor.yaml").write_text(content, encoding="utf-8")
    probe = SensorProbe(ros)
    sensor = probe.start(Parameter("state_directory", value=str(tmp_path / "state")))
    status = probe.wait_for_status("gauge_0", Level.WARN, "not tared")
    assert said in status.message
    assert sensor.get_parameter("strain_offsets").value == [0.0]
    probe.wait_for_force_stamps(0.2)  # and it measures


def test_a_tare_that_cannot_be_kept_is_applied_answered_false_and_reported(
    ros: RosHarness, tmp_path: Path
) -> None:
    blocked = tmp_path / "not_a_directory"
    blocked.write_text("a file where the state directory should be", encoding="utf-8")
    probe = SensorProbe(ros)
    sensor = probe.start(TARE_WINDOW, Parameter("state_directory", value=str(blocked)))
    probe.wait_for_force_stamps(0.5)
    response = probe.tare()
    assert not response.success
    assert "applied but not kept (lost at a restart)" in response.message
    np.testing.assert_allclose(
        sensor.get_parameter("strain_offsets").value, [ZERO_OFFSET], rtol=0.01
    )
    status = probe.wait_for_status("gauge_0", Level.WARN, "tare not kept, lost at a restart")
    assert str(blocked) in status.message


def test_offsets_from_a_parameters_file_count_as_a_zero(ros: RosHarness) -> None:
    probe = SensorProbe(ros)
    probe.start(Parameter("strain_offsets", value=[ZERO_OFFSET]))
    status = probe.wait_for_status("gauge_0", Level.OK)
    assert values(status)["zero"] == "strain_offsets parameter"
