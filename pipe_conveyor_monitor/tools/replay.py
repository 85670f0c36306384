"""replay: plays recordings back into ROS 2, as ``ros2 bag play`` does (rosbag2 is not on
PyPI), with ``/clock`` from the recording's time for nodes on ``use_sim_time``.

    replay FILE.mcap... [--rate R] [--start T] [--end T] [--topics T ...]
           [--exclude T ...] [--remap OLD:=NEW ...] [--loop] [--no-clock]

The recorded bytes go out unchanged on the recorded topics (renamed by ``--remap``), each
with the QoS its publishers offered, at the recorded pace (``--rate`` times faster), in
log-time order across files (the split parts of a run play as one; a truncated file plays up
to its damage). ``/rosout``, ``/parameter_events`` and ``/clock`` are left out unless named
with ``--topics``. ``--start``/``--end``: s from the start of the recording or an ISO time.
SIGINT or SIGTERM stops it cleanly. At the end it prints how late messages went out, and
what of the files was damaged (the chunks it skipped, where a file's reading stopped); it
exits with status 1 when it skipped damage (a damaged chunk, a damaged record), 0 when it
played everything there was (an unfinished file's end is not damage).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.core.exit_status import StartupError
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.messages import message_class, stamp_from_ns
from pipe_conveyor_monitor.nodes.process import StopSignal, init_context
from pipe_conveyor_monitor.review.batch_order import messages_in_order
from pipe_conveyor_monitor.review.playback import Pace, TopicChoice, recorded_qos
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.report import file_lines
from pipe_conveyor_monitor.tools.cli import REFUSED, refuse
from pipe_conveyor_monitor.tools.time_arguments import time_argument

SKIPPED_DAMAGE = 1

__all__ = ["main"]

MAX_WAIT_S = 0.01
PROGRESS_PERIOD_S = 0.2
CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DISCOVERY_S = 1.0
"""Pause after the publishers are made, so that subscribers have matched before the first."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="replay", description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--rate", type=float, default=1.0, help="times the recorded pace")
    parser.add_argument("--start", help="s from the start of the recording, or an ISO time")
    parser.add_argument("--end", help="s from the start of the recording, or an ISO time")
    parser.add_argument("--topics", nargs="*", default=[], help="only these topics")
    parser.add_argument("--exclude", nargs="*", default=[], help="not these topics")
    parser.add_argument("--remap", action="append", default=[], metavar="OLD:=NEW")
    parser.add_argument("--loop", action="store_true", help="play again and again")
    parser.add_argument("--no-clock", action="store_true", help="publish no /clock")
    return parser


def _profile(offered_qos_profiles: str) -> QoSProfile:
    qos = recorded_qos(offered_qos_profiles)
    return QoSProfile(
        depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE
        if qos.reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if qos.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


class _Player:
    """A publisher per chosen topic (made before the first message, so that subscribers
    match them in time), a /clock, and how late each message went out.
    """

    def __init__(
        self, node: Node, recordings: Recordings, choice: TopicChoice, *, clock: bool
    ) -> None:
        self.recordings = recordings
        self.late_ns: list[int] = []
        self.clock = node.create_publisher(Clock, "/clock", CLOCK_QOS) if clock else None
        self.publishers: dict[str, Publisher[Any]] = {}
        for channel in recordings.channels().values():
            if not choice.plays(channel.topic):
                continue
            try:
                kind = message_class(channel.type_name)
            except (ImportError, AttributeError, ValueError):
                print(
                    f"replay: {channel.topic}: no {channel.type_name} here; not played",
                    file=sys.stderr,
                )
                continue
            self.publishers[channel.topic] = node.create_publisher(
                kind, choice.name(channel.topic), _profile(channel.offered_qos_profiles)
            )

    def play(self, pace: Pace, window: tuple[int, int], stop: StopSignal) -> None:
        """One pass over the window (ns), each message at its due time, until a stop."""
        start_ns, end_ns = window
        progress = _Progress(start_ns, end_ns)
        for message in messages_in_order(self.recordings, start_ns=start_ns, end_ns=end_ns):
            publisher = self.publishers.get(message.topic)
            if publisher is None:
                continue
            due = pace.due_ns(message.log_time_ns)
            while (ahead := due - time.monotonic_ns()) > 0:
                if stop.requested.wait(min(ahead / NS_PER_S, MAX_WAIT_S)):
                    return
            if stop.requested.is_set():
                return
            if self.clock is not None:
                self.clock.publish(Clock(clock=stamp_from_ns(message.log_time_ns)))
            publisher.publish(message.data)
            self.late_ns.append(time.monotonic_ns() - due)
            progress.show(message.log_time_ns)


class _Progress:
    """A progress line on a terminal, none otherwise."""

    def __init__(self, origin_ns: int, last_ns: int) -> None:
        self.origin_ns = origin_ns
        self.total_s = (last_ns - origin_ns) / NS_PER_S
        self.shown = 0.0 if sys.stderr.isatty() else float("inf")

    def show(self, log_time_ns: int) -> None:
        if time.monotonic() - self.shown > PROGRESS_PERIOD_S:
            self.shown = time.monotonic()
            done = (log_time_ns - self.origin_ns) / NS_PER_S
            print(
                f"\rreplay: {done:8.1f} of {self.total_s:.1f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )


def main(argv: Sequence[str] | None = None) -> int:
    """Play; 0 at the end or on a signal, 1 when damage was skipped, 2 when the files or
    arguments cannot be used.
    """
    with StopSignal() as stop:
        arguments = _parser().parse_args(argv)
        try:
            recordings = Recordings(arguments.files)
            first, last = recordings.span_ns()
            start = time_argument(arguments.start, first) or first
            end = time_argument(arguments.end, first) or last + 1
            choice = TopicChoice.of(arguments.topics, arguments.exclude, arguments.remap)
            if not arguments.rate > 0:
                raise StartupError(f"--rate must be > 0, got {arguments.rate}")
            context = init_context(["replay"])
        except REFUSED as error:
            return refuse("replay", error)
        node = Node("replay", context=context)
        try:
            player = _Player(node, recordings, choice, clock=not arguments.no_clock)
            stop.requested.wait(DISCOVERY_S)
            while not stop.requested.is_set():
                player.play(Pace(start, time.monotonic_ns(), arguments.rate), (start, end), stop)
                if not arguments.loop:
                    break
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        if sys.stderr.isatty():
            print(file=sys.stderr)
        print(_lateness(player.late_ns))
    return _damage_said(recordings)


def _damage_said(recordings: Recordings) -> int:
    """Print what was damaged in the files played; 1 if damage was skipped, else 0."""
    skipped = False
    for summary in recordings.files:
        damaged = bool(summary.lost) or (summary.stopped or "").startswith("damage")
        if damaged or summary.summary_damage or not summary.finished:
            for line in file_lines(summary, recordings.span_ns()[0]):
                print(f"replay: {line.strip()}", file=sys.stderr)
        skipped = skipped or damaged
    return SKIPPED_DAMAGE if skipped else 0


def _lateness(late_ns: list[int]) -> str:
    if not late_ns:
        return "replay: nothing played"
    ordered = sorted(late_ns)
    p50 = ordered[len(ordered) // 2] / 1e6
    p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))] / 1e6
    return (
        f"replay: {len(ordered)} messages; late against their due time: median {p50:.3f} ms, "
        f"p99 {p99:.3f} ms, most {ordered[-1] / 1e6:.3f} ms"
    )


if __name__ == "__main__":
    sys.exit(main())
