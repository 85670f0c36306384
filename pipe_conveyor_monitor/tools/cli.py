"""The command boundary: the error roots of the layers below, each turned into one line on
standard error and exit status 2. A tool's work raises them; only here do they become
statuses.
"""

from __future__ import annotations

import sys

from pipe_conveyor_monitor.acquisition.errors import AcquisitionError
from pipe_conveyor_monitor.calibration.errors import CalibrationInputError
from pipe_conveyor_monitor.core.config_files import ConfigFileError
from pipe_conveyor_monitor.core.exit_status import UNUSABLE, StartupError
from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.tools.errors import ToolError
from pipe_conveyor_monitor.virtual_rig.errors import VirtualRigError

__all__ = ["REFUSED", "refuse"]

REFUSED: tuple[type[Exception], ...] = (
    AcquisitionError,
    CalibrationInputError,
    ConfigFileError,
    ModelDomainError,
    ReviewError,
    StartupError,
    ToolError,
    VirtualRigError,
    OSError,
)
"""What a tool refuses with one line: its inputs, never its own faults (those keep their
traceback)."""


def refuse(program: str, error: Exception) -> int:
    """Print ``program: error: <why>`` on standard error; the status to exit with."""
    print(f"{program}: error: {error}", file=sys.stderr)
    return UNUSABLE
