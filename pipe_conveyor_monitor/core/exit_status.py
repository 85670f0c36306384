"""The exit statuses every command of the suite ends with, and the error that means a
process cannot start (plain Python: the tools that read files import it without ROS).
"""

from __future__ import annotations

import signal

__all__ = ["FAILED", "INTERRUPTED", "OK", "UNUSABLE", "StartupError"]

OK = 0
FAILED = 1
"""It ran and stopped short: the executor died or stalled, a replay skipped damage."""
UNUSABLE = 2
"""It could not start: an argument, a file or a parameter it was given cannot be used."""
INTERRUPTED = 128 + signal.SIGINT
"""A tool stopped by Ctrl-C while it worked, as a shell reports death by SIGINT."""


class StartupError(ValueError):
    """The process cannot start from its arguments; the message says why (exit UNUSABLE)."""
