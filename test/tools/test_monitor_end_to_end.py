"""The whole suite in one process on a scenario: the overload is detected from the stamps,
and the MCAP holds exactly what was published, read back with rosbags.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap_files import counts, read_with_rosbags
from model_probe import values
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from rrd_files import column_values, read_rrd
from scenario_files import lump_scenario
from suite_run import start_suite

from pipe_conveyor_monitor.nodes.recording_bridge import GRAPH_INFRASTRUCTURE
from pipe_conveyor_monitor.recording.loss_counter import TopicLosses

pytestmark = pytest.mark.ros

NO_LOSSES = TopicLosses(0, 0, 0)

LUMP_START_S, DEBOUNCE_S = 2.5, 0.5
FILTER_DELAY_S = 0.05  # group delay of the 4th-order 20 Hz Butterworth is about 0.03 s


def test_the_injected_overload_is_warned_within_debounce_and_every_message_is_recorded(
    ros: RosHarness, tmp_path: Path
) -> None:
    scenario_path = lump_scenario(
        tmp_path / "lump.yaml", duration=5.0, lump_start=LUMP_START_S, lump_duration=2.0
    )
    output = tmp_path / "recordings"
    run = start_suite(
        ros,
        scenario_path,
        output,
        # transitions only, and no staleness while the suite is being stopped
        [Parameter("diagnostic_period", value=60.0), Parameter("stale_timeout", value=60.0)],
    )
    ros.spin_until(
        lambda: bool(run.events(state="opened", rule="exceeds_prediction")),
        awaiting="the overload event",
        timeout_s=15.0,
    )
    ros.spin_until(lambda: run.feed.finished, awaiting="the end of the scenario", timeout_s=15.0)

    # the latency from the stamps: the rig's clock starts at its first sample
    (event,) = run.events(state="opened", rule="exceeds_prediction")
    assert run.events(state="opened", rule="absolute_limit") == []
    detected = float(values(event)["time_s"])
    assert (
        DEBOUNCE_S
        <= detected - (run.first_sample_s() + LUMP_START_S)
        <= (DEBOUNCE_S + FILTER_DELAY_S)
    )
    diagnostics = [
        s
        for array in run.observer.received["/diagnostics"]
        for s in array.status
        if s.name == "/supervisor: overload"
    ]
    assert any(s.level == b"\x01" and "exceeds_prediction" in s.message for s in diagnostics)

    # stop the publishers, let what is in flight arrive, then finish the file
    run.stop_publishers()
    supervisor = run.supervisor

    def recorded_besides_the_log() -> int:
        status = supervisor.recorder_status()
        losses = supervisor.losses()
        return status.written - sum(
            losses.get(topic, NO_LOSSES).taken for topic in GRAPH_INFRASTRUCTURE
        )

    ros.spin_until(
        lambda: recorded_besides_the_log() == sum(run.observer.counts().values()),
        awaiting="the recorder to have written what the observer received",
    )
    ros.executor.remove_node(supervisor)
    supervisor.destroy_node()

    recorded = read_with_rosbags(sorted(output.glob("*.mcap")))
    assert counts(recorded).pop("/rosout") > 0  # the log is recorded too
    assert {
        t: n for t, n in counts(recorded).items() if t not in GRAPH_INFRASTRUCTURE
    } == run.observer.counts()
    recorded_forces = [
        r.message.wrench.force.x for r in recorded if r.topic == "/belt/lateral_force"
    ]
    assert recorded_forces == [
        m.wrench.force.x for m in run.observer.received["/belt/lateral_force"]
    ]
    assert supervisor.recorder_status().not_written == 0
    # the viewer got the same force series
    (viewer,) = output.glob("monitor_*.rrd")
    rrd = read_rrd(viewer)
    assert column_values(rrd, "/conveyor/force/measured/gauge_0") == recorded_forces
