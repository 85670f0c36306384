"""What every node of the suite does before its own work: ROS time guarded, its parameters
declared from its table and every change checked against it, its diagnostics reporter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsReporter, Reports
from pipe_conveyor_monitor.nodes.ros_parameters import (
    NodeParameter,
    check_parameters,
    declare_node_parameters,
    reject_unknown_parameters,
)
from pipe_conveyor_monitor.nodes.ros_time_guard import LOG_THROTTLE_S, guard_ros_time

__all__ = ["SuiteNode"]


class SuiteNode(Node):
    """A node of the suite. On construction: ``use_sim_time`` made read-only and /clock
    screened (a refusal goes to :meth:`refuse_clock`), every parameter of ``parameters``
    declared (a value it cannot use, or a name it does not have, raises ParameterError).
    A change at run time is checked against the table, then by :meth:`validate_parameters`,
    and once taken handed to :meth:`apply_parameters`.
    """

    def __init__(
        self,
        name: str,
        parameters: Mapping[str, NodeParameter],
        **kwargs: Any,  # noqa: ANN401 (rclpy.node.Node's keywords)
    ) -> None:
        super().__init__(name, **kwargs)
        self.parameter_table = dict(parameters)
        self._clock_guard = guard_ros_time(self, self.refuse_clock)
        declare_node_parameters(self, self.parameter_table)
        reject_unknown_parameters(self)
        self.add_on_set_parameters_callback(self._check_change)
        self.add_post_set_parameters_callback(self.apply_parameters)

    def parameter_values(self) -> dict[str, Any]:
        """Every parameter of the table, by name, as it is now."""
        return {name: self.get_parameter(name).value for name in self.parameter_table}

    def validate_parameters(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        """Whether a change each parameter's range allows makes settings the node can use
        (every change does, unless a node says otherwise).
        """
        return SetParametersResult(successful=True)

    def apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        """Take a change that passed the checks (nothing to take, unless a node says so)."""

    def refuse_clock(self, reason: str) -> None:
        """A /clock message that is no time: logged (every 5 s at most, with the count)."""
        self.get_logger().warning(
            f"refused a /clock message: {reason} ({self._clock_guard.count} so far)",
            throttle_duration_sec=LOG_THROTTLE_S,
        )

    def diagnostics_reporter(
        self, collect: Callable[[], Reports], *, log_changes: bool = True
    ) -> DiagnosticsReporter:
        """The node's reporter on /diagnostics, with its ``hardware_id`` and period."""
        values = self.parameter_values()
        return DiagnosticsReporter(
            self,
            hardware_id=str(values["hardware_id"]),
            period_s=float(values["diagnostic_period"]),
            collect=collect,
            log_changes=log_changes,
        )

    def _check_change(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        checked = check_parameters(self.parameter_table, parameters)
        return checked if not checked.successful else self.validate_parameters(parameters)
