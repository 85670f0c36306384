"""What every node of the suite does before its own work: ROS time guarded, its parameters
declared from its settings class and every change checked against them, its settings built
back from them, its diagnostics reporter.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.core.settings import settings_from
from pipe_conveyor_monitor.nodes.diagnostics import (
    DiagnosticsReporter,
    DiagnosticsSettings,
    Reports,
)
from pipe_conveyor_monitor.nodes.ros_parameters import (
    check_parameters,
    declare_node_parameters,
    node_parameters,
    reject_unknown_parameters,
)
from pipe_conveyor_monitor.nodes.ros_time_guard import LOG_THROTTLE_S, guard_ros_time

__all__ = ["SuiteNode"]

S = TypeVar("S")


class SuiteNode(Node, Generic[S]):
    """A node of the suite, set with ``settings_kind`` (a settings dataclass whose defaults
    are the node's). On construction: ``use_sim_time`` made read-only and /clock screened
    (a refusal goes to :meth:`refuse_clock`), every setting declared as a parameter (a value
    it cannot use, or a name it does not have, raises ParameterError). A change at run time
    is checked against the declarations, then by :meth:`validate_parameters`, and once
    taken handed to :meth:`apply_parameters`.
    """

    def __init__(
        self,
        name: str,
        settings_kind: type[S],
        **kwargs: Any,  # noqa: ANN401 (rclpy.node.Node's keywords)
    ) -> None:
        super().__init__(name, **kwargs)
        self._settings_kind = settings_kind
        self.parameter_table = node_parameters(settings_kind())
        self._clock_guard = guard_ros_time(self, self.refuse_clock)
        declare_node_parameters(self, self.parameter_table)
        reject_unknown_parameters(self)
        self.add_on_set_parameters_callback(self._check_change)
        self.add_post_set_parameters_callback(self.apply_parameters)

    def parameter_values(self) -> dict[str, Any]:
        """Every parameter of the table, by name, as it is now."""
        return {name: self.get_parameter(name).value for name in self.parameter_table}

    def settings(self, changed: Sequence[Parameter[Any]] = ()) -> S:
        """The node's settings from its parameters as they are now, with ``changed`` (a
        change not yet taken) applied.

        Raises:
            ValueError: what the settings' own checks raise (naming what is wrong).
        """
        values = self.parameter_values() | {p.name: p.value for p in changed}
        return settings_from(self._settings_kind, values)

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
        settings = settings_from(DiagnosticsSettings, self.parameter_values())
        return DiagnosticsReporter(
            self,
            hardware_id=settings.hardware_id,
            period_s=settings.diagnostic_period,
            collect=collect,
            log_changes=log_changes,
        )

    def _check_change(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        checked = check_parameters(self.parameter_table, parameters)
        return checked if not checked.successful else self.validate_parameters(parameters)
