"""What a recording depends on, written into it as MCAP metadata records.

- ``software``: the package and its version, rclpy's, the middleware;
- ``conveyor``: the hardware id, the supervisor's namespace and name, and the id of its run
  (every overload event it publishes carries it as ``run``);
- ``parameters <node>``: every parameter of the supervisor at start, and of the suite's
  other nodes in its namespace (strain_sensor, lateral_force_model) as soon as they appear
  in the graph, read through their parameter services (gains, tare offsets, Q and C, the
  scenario, ...). Values are written as ROS shows them (``ros2 param get``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from rcl_interfaces.msg import ParameterValue
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

import pipe_conveyor_monitor

__all__ = ["RecordedContext", "parameter_text"]

PEERS = ("strain_sensor", "lateral_force_model")
LOOK_PERIOD_S = 2.0

SetMetadata = Callable[[str, dict[str, str]], None]


def parameter_text(value: Any) -> str:  # noqa: ANN401 (any parameter value)
    """A parameter's value as the ``parameters <node>`` metadata records hold it."""
    if isinstance(value, list | tuple) or hasattr(value, "tolist"):
        return repr(list(value))
    return str(value)


def _rclpy_version() -> str:
    try:
        return version("ros-rclpy")
    except PackageNotFoundError:
        return "from the ROS installation"


class RecordedContext:
    """Writes the context records through ``set_metadata`` and keeps them up to date."""

    def __init__(
        self, node: Node, hardware_id: str, set_metadata: SetMetadata, *, run_id: str
    ) -> None:
        self._node = node
        self._set = set_metadata
        self._asked: set[str] = set()
        self._clients: dict[str, AsyncParameterClient] = {}
        set_metadata(
            "software",
            {
                "package": "pipe_conveyor_monitor",
                "version": pipe_conveyor_monitor.__version__,
                "rclpy": _rclpy_version(),
                "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp (default)"),
            },
        )
        set_metadata(
            "conveyor",
            {
                "hardware_id": hardware_id,
                "namespace": node.get_namespace(),
                "supervisor": node.get_fully_qualified_name(),
                "run": run_id,
            },
        )
        own = node.get_parameters_by_prefix("")
        set_metadata(
            f"parameters {node.get_fully_qualified_name()}",
            {name: parameter_text(p.value) for name, p in sorted(own.items())},
        )
        node.create_timer(LOOK_PERIOD_S, self._look_for_peers)

    def _look_for_peers(self) -> None:
        namespace = self._node.get_namespace()
        for name, node_namespace in self._node.get_node_names_and_namespaces():
            peer = f"{node_namespace.rstrip('/')}/{name}"
            if name not in PEERS or node_namespace != namespace or peer in self._asked:
                continue
            client = self._clients.setdefault(peer, AsyncParameterClient(self._node, peer))
            if client.services_are_ready():
                self._asked.add(peer)
                self._ask(peer, client)

    def _ask(self, peer: str, client: AsyncParameterClient) -> None:
        def listed(future: Future[Any]) -> None:
            result = future.result()
            if result is None:
                self._asked.discard(peer)  # ask again next time
                return
            names = sorted(result.result.names)
            client.get_parameters(names, callback=lambda got: self._got(peer, names, got))

        client.list_parameters(callback=listed)

    def _got(self, peer: str, names: list[str], future: Future[Any]) -> None:
        result = future.result()
        if result is None:
            self._asked.discard(peer)
            return
        values: list[ParameterValue] = list(result.values)
        self._set(
            f"parameters {peer}",
            {
                n: parameter_text(parameter_value_to_python(v))
                for n, v in zip(names, values, strict=True)
            },
        )
