"""The station example as a plant runs it, and how fast each node's command starts.

    PYTHONPATH=test:bench .venv/bin/python bench/station.py [--seconds 30] [--trials 9]
        [--smoke] [--json FILE]

Station load: the shipped six-gauge station (the strain_sensor polling a transmitter at
200 Hz and publishing at 100 Hz per gauge, the plant_feed polling the PLC, the model, the
recording supervisor serving its alarm registers), against pymodbus stand-ins of the
transmitter and the PLC on loopback, run two ways: as one process (``monitor
--params-file``) and as the units in deploy/ start it, a process per node (their ExecStart
lines). Figures: CPU per process over ``--seconds`` after a warm-up, and force messages
lost: those a subscriber in this process heard in the window that the supervisor's MCAP
files do not hold (the publishers' sequence numbers say how many were published, so the
subscriber's own losses show too). Target: 0 lost as processes.

Start-up: each node's command, exec to READY=1 on its NOTIFY_SOCKET (built and spinning)
and to its node discoverable in this process's graph, against a bare rclpy node's process
(rclpy imported, a node made, READY sent, spinning) in the same run; the median of
``--trials``. Target: exec to READY <= 1.5 x bare. (Discovery adds DDS's own announcement
timing, the same for any node: it varies from trial to trial by up to 3 s.)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import itertools
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from common import REPO, Result, arguments, report
from deployment import NODES, StationPorts, UnitProcess, station_file, unit_variables
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from modbus_server import LoopbackModbusServer
from process_cpu import cpu_seconds
from pymodbus.client import ModbusTcpClient
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.subscription import MessageInfo
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.units import stamp_ns
from pipe_conveyor_monitor.nodes.executors import node_executor, with_message_info
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

VENV = REPO / ".venv"
WARM_UP_S = 8.0
SMOKE_WARM_UP_S = 4.0
BRIDGE_OUTPUT = 0.1  # mV/V on every gauge
FEED_REGISTERS = [1000, 200]  # 100.0 t/h, 2.00 m/s
STARTUP_TARGET = 1.5
BARE_NODE = """
import os, socket, rclpy, rclpy.node
from rclpy.signals import SignalHandlerOptions
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # SIGTERM: the default, at once
node = rclpy.node.Node("bare_node", namespace=os.environ["STARTUP_NAMESPACE"])
socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM).sendto(b"READY=1", os.environ["NOTIFY_SOCKET"])
rclpy.spin(node)
"""


class ForceWindow:
    """The force messages heard while counting, as (frame id, stamp in ns), and how many were
    published meanwhile: per publisher, the last sequence number less the first, plus one.
    """

    def __init__(self) -> None:
        self.counting = False
        self.heard: set[tuple[str, int]] = set()
        self.numbers: dict[bytes, list[int]] = {}

    def __call__(self, data: bytes, info: MessageInfo) -> None:
        if not self.counting:
            return
        gid, number = info["publisher_gid"], info["publication_sequence_number"]
        assert gid is not None
        assert number is not None
        header = deserialize_message(data, WrenchStamped).header
        self.heard.add((header.frame_id, stamp_ns(header.stamp.sec, header.stamp.nanosec)))
        seen = self.numbers.setdefault(bytes(gid["data"]), [number, number])
        seen[0], seen[1] = min(seen[0], number), max(seen[1], number)

    def published(self) -> int:
        return sum(last - first + 1 for first, last in self.numbers.values())


def recorded(directory: Path) -> set[tuple[str, int]]:
    """The force messages of the MCAP files under ``directory``: (frame id, stamp in ns)."""
    found = set()
    for path in directory.rglob("*.mcap"):
        with path.open("rb") as stream:
            for _, _, message in make_reader(stream).iter_messages(
                topics=["/belt/lateral_force"], log_time_order=False
            ):
                header = deserialize_message(message.data, WrenchStamped).header
                found.add((header.frame_id, stamp_ns(header.stamp.sec, header.stamp.nanosec)))
    return found


def wait(ros: RosHarness, seconds: float) -> None:
    until = time.monotonic() + seconds
    ros.spin_until(lambda: time.monotonic() >= until, awaiting="time", timeout_s=seconds + 10)


def measured_run(
    ros: RosHarness, window: ForceWindow, pids: dict[str, int], seconds: float, warm_up_s: float
) -> dict[str, float]:
    """% of a core per process over ``seconds`` after ``warm_up_s``, counting forces."""
    wait(ros, warm_up_s)
    start, cpu = time.monotonic(), {name: cpu_seconds(pid) for name, pid in pids.items()}
    window.counting = True
    wait(ros, seconds)
    window.counting = False
    elapsed = time.monotonic() - start
    return {name: 100.0 * (cpu_seconds(pid) - cpu[name]) / elapsed for name, pid in pids.items()}


def station_rows(directory: Path, seconds: float, warm_up_s: float) -> list[Result]:
    ports = StationPorts()
    plant = station_file(directory, ports)
    rows = []
    with (
        LoopbackModbusServer(ports.transmitter) as transmitter,
        LoopbackModbusServer(ports.plc, registers=102) as plc,
        RosHarness(node_executor) as ros,
    ):
        transmitter.set_registers(
            0,
            ModbusTcpClient.convert_to_registers(
                [BRIDGE_OUTPUT] * 6, ModbusTcpClient.DATATYPE.FLOAT32
            ),
        )
        plc.set_registers(100, FEED_REGISTERS)
        for shape in ("one process", "processes"):
            window = ForceWindow()
            listener = ros.node(f"force_window_{shape.replace(' ', '_')}")
            listener.create_subscription(
                WrenchStamped, "belt/lateral_force", with_message_info(window), SENSOR_QOS, raw=True
            )
            run = directory / shape.replace(" ", "_")
            run.mkdir()
            if shape == "one process":
                output = run / "recordings"
                monitor = subprocess.Popen(
                    [
                        str(VENV / "bin" / "monitor"),
                        "--params-file",
                        str(plant),
                        "--output",
                        str(output),
                    ],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                shares = measured_run(ros, window, {"monitor": monitor.pid}, seconds, warm_up_s)
                monitor.send_signal(signal.SIGINT)
                monitor.wait(timeout=60)
            else:
                units = {n: UnitProcess(n, run, VENV, unit_variables(plant)) for n in NODES}
                try:
                    shares = measured_run(
                        ros,
                        window,
                        {n: u.process.pid for n, u in units.items()},
                        seconds,
                        warm_up_s,
                    )
                finally:
                    for unit in units.values():
                        unit.stop()
                        unit.close()
            ros.executor.remove_node(listener)
            listener.destroy_node()
            lost = len(window.heard - recorded(run))
            for name, share in shares.items():
                rows.append(
                    Result(
                        benchmark="station",
                        figure=f"station example as {shape}: {name} CPU",
                        value=share,
                        unit="% of a core",
                    )
                )
            rows.append(
                Result(
                    benchmark="station",
                    figure=f"station example as {shape}: force messages lost",
                    value=lost,
                    unit="messages",
                    target="0" if shape == "processes" else "",
                    met=lost == 0 if shape == "processes" else None,
                    note=f"of {len(window.heard)} heard here, {window.published()} published "
                    f"in {seconds:g} s (sequence numbers)",
                )
            )
    return rows


@dataclasses.dataclass(frozen=True)
class Startup:
    """One start of a command, from exec, s."""

    ready_s: float
    """to READY=1 on its NOTIFY_SOCKET (its node built and spinning: what systemd waits for)"""
    discoverable_s: float
    """to its node's name in the graph of another process (DDS discovery included)"""


def startup(
    command: Sequence[str], name: str, namespace: str, observer: Node, directory: Path
) -> Startup:
    """Start ``command`` (its node ``namespace/name``) once, then stop it with SIGTERM. Each
    start in a namespace of its own: a node that was killed stays in the graph a while.
    """
    address = str(directory / "startup.notify")
    Path(address).unlink(missing_ok=True)
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as notify:
        notify.bind(address)
        notify.setblocking(False)
        start = time.monotonic()
        process = subprocess.Popen(
            command,
            cwd=directory,
            env=os.environ | {"NOTIFY_SOCKET": address, "STARTUP_NAMESPACE": namespace},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        ready = discoverable = None
        try:
            while ready is None or discoverable is None:
                if process.poll() is not None:
                    raise RuntimeError(f"{command[0]} ended with status {process.returncode}")
                if time.monotonic() - start > 60.0:
                    raise RuntimeError(f"{name} not ready and discoverable after 60 s")
                with contextlib.suppress(BlockingIOError):
                    if notify.recv(64) == b"READY=1":
                        ready = time.monotonic() - start
                if discoverable is None and (name, namespace) in graph(observer):
                    discoverable = time.monotonic() - start
                time.sleep(0.002)
        finally:
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=30)
    return Startup(ready, discoverable)


def graph(observer: Node) -> list[tuple[str, str]]:
    return observer.get_node_names_and_namespaces()


def startup_rows(directory: Path, trials: int) -> list[Result]:
    plant = station_file(directory, StationPorts())

    def node_command(node: str) -> Callable[[str], list[str]]:
        def command(namespace: str) -> list[str]:
            ros = ["--ros-args", "--params-file", str(plant), "-r", f"__ns:={namespace}"]
            return [str(VENV / "bin" / node), *ros]

        return command

    starts = itertools.count()
    with RosHarness(node_executor) as ros:
        observer = ros.node("startup_observer")

        def medians(command: Callable[[str], list[str]], name: str) -> Startup:
            """The medians of ``trials`` starts of ``command(namespace)``."""
            found = []
            for _ in range(trials):
                namespace = f"/startup_{next(starts)}"
                found.append(startup(command(namespace), name, namespace, observer, directory))
            return Startup(
                statistics.median(s.ready_s for s in found),
                statistics.median(s.discoverable_s for s in found),
            )

        bare = medians(lambda _: [sys.executable, "-c", BARE_NODE], "bare_node")
        rows = []
        for node in NODES:
            found = medians(node_command(node), node)
            rows += [
                Result(
                    benchmark="station",
                    figure=f"start-up: {node}, exec to READY",
                    value=found.ready_s,
                    unit="s",
                    floor=bare.ready_s,
                    target=f"<= {STARTUP_TARGET:g} x bare rclpy",
                    met=found.ready_s <= STARTUP_TARGET * bare.ready_s,
                    note=f"median of {trials}; floor: a bare rclpy node's process",
                ),
                Result(
                    benchmark="station",
                    figure=f"start-up: {node}, exec to discoverable",
                    value=found.discoverable_s,
                    unit="s",
                    floor=bare.discoverable_s,
                    note=f"median of {trials}; DDS discovery's own timing included",
                ),
            ]
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--trials", type=int, default=9)
    options = arguments(__doc__, parser)
    seconds, trials = (1.0, 1) if options.smoke else (options.seconds, options.trials)
    warm_up_s = SMOKE_WARM_UP_S if options.smoke else WARM_UP_S
    with tempfile.TemporaryDirectory() as scratch:
        directory = Path(scratch)
        rows = startup_rows(directory, trials) + station_rows(directory, seconds, warm_up_s)
    report(rows, options.json)


if __name__ == "__main__":
    main()
