"""When a node last took an input and last gave an output: every status says it, so that a
node alive but idle (a source that stopped, a feed held) is told apart from one at work.
"""

from __future__ import annotations

from pipe_conveyor_monitor.detection.numbers import fixed

__all__ = ["Activity"]


class Activity:
    """The latest input and output times (s, the node's clock; None: none yet)."""

    def __init__(self) -> None:
        self.last_input: float | None = None
        self.last_output: float | None = None

    def took(self, now: float) -> None:
        """An input arrived at ``now``."""
        self.last_input = now

    def gave(self, now: float) -> None:
        """An output went out at ``now``."""
        self.last_output = now

    def values(self, now: float) -> dict[str, str]:
        """``last_input_s_ago`` and ``last_output_s_ago`` at ``now`` (s, or ``never``)."""
        return {
            "last_input_s_ago": _ago(self.last_input, now),
            "last_output_s_ago": _ago(self.last_output, now),
        }


def _ago(time: float | None, now: float) -> str:
    return "never" if time is None else fixed(max(0.0, now - time), 3)
