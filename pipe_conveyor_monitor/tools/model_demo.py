"""model_demo: the lateral_force_model node fed the study rig's five particle sizes at
rated feed (600 t/h, 2 m/s), printing each prediction next to the study's DEM value.

    python -m pipe_conveyor_monitor.tools.model_demo [--params-file FILE.yaml]

Everything runs in this process: the real node, a feed publisher and a listener, on one
rclpy executor in a context of their own.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.topics import FILL_RATIO, MASS_FLOW, PARTICLE_SIZE, PREDICTED_FORCE
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.spinning import SpinTimeoutError, spin_until

__all__ = ["main"]

RATED_MASS_FLOW = 600.0 / 3.6  # kg/s (600 t/h)
STUDY_FEED = ((0.010, 31.5), (0.020, 44.9), (0.030, 57.2), (0.040, 64.3), (0.050, 70.1))
"""(particle size in m, the study's simulated mean lateral force in N) at rated feed."""
TIMEOUT_S = 10.0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="model_demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("--params-file", help="parameters file for lateral_force_model")
    arguments = parser.parse_args(argv)
    ros_args = (
        ["--ros-args", "--params-file", arguments.params_file] if arguments.params_file else []
    )
    context = Context()
    rclpy.init(args=["model_demo", *ros_args], context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes: list[Node] = []
    try:
        model = LateralForceModelNode(context=context)
        feed = Node("study_rig_feed", context=context)
        nodes = [model, feed]
        for node in nodes:
            executor.add_node(node)
        _run(executor, feed)
    except SpinTimeoutError as error:
        print(f"model_demo: error: {error}", file=sys.stderr)
        return 1
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


def _run(executor: SingleThreadedExecutor, feed: Node) -> None:
    predictions: list[WrenchStamped] = []
    fill_ratios: list[float] = []
    diagnostics: list[DiagnosticArray] = []
    size_pub = feed.create_publisher(Float64, PARTICLE_SIZE.name, STREAM_QOS)
    flow_pub = feed.create_publisher(Float64, MASS_FLOW.name, STREAM_QOS)
    feed.create_subscription(WrenchStamped, PREDICTED_FORCE.name, predictions.append, STREAM_QOS)
    feed.create_subscription(
        Float64, FILL_RATIO.name, lambda m: fill_ratios.append(m.data), STREAM_QOS
    )
    feed.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, STREAM_QOS)
    spin_until(
        executor,
        lambda: size_pub.get_subscription_count() > 0 and flow_pub.get_subscription_count() > 0,
        timeout_s=TIMEOUT_S,
        awaiting="lateral_force_model to subscribe to the feed",
    )
    flow_pub.publish(Float64(data=RATED_MASS_FLOW))
    print("particle size   mass flow   fill ratio   predicted force   study (DEM)   error")
    for size, study_force in STUDY_FEED:
        size_pub.publish(Float64(data=size))
        spin_until(
            executor,
            _grown(predictions, fill_ratios),
            timeout_s=TIMEOUT_S,
            awaiting=f"a prediction for {size} m",
        )
        force = predictions[-1].wrench.force.x
        print(
            f"{size * 1e3:10.0f} mm  {RATED_MASS_FLOW:7.2f} kg/s  {fill_ratios[-1]:10.3f}"
            f"  {force:14.2f} N  {study_force:10.1f} N"
            f"  {100 * (force - study_force) / study_force:+5.1f} %"
        )
    spin_until(
        executor, lambda: bool(diagnostics), timeout_s=TIMEOUT_S, awaiting="a diagnostics report"
    )
    status = diagnostics[-1].status[0]
    print(f"diagnostics: {Level(status.level[0]).name}: {status.message}")


def _grown(*streams: list[Any]) -> Callable[[], bool]:
    """A predicate that holds once every one of ``streams`` has one more entry than now."""
    targets = [len(stream) + 1 for stream in streams]
    return lambda: all(len(s) >= t for s, t in zip(streams, targets, strict=True))


if __name__ == "__main__":
    sys.exit(main())
