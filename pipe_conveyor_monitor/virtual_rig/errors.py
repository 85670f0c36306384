"""The virtual rig's errors, each a :class:`~pipe_conveyor_monitor.tools.errors.ToolError`
so that the command prints one line and exits 2.
"""

from __future__ import annotations

from pipe_conveyor_monitor.tools.errors import ToolError, ToolInputError

__all__ = ["EngineMissingError", "RigConfigError", "SimulationFailedError", "UnstableTimeStepError"]


class RigConfigError(ToolInputError):
    """The rig's configuration file cannot be used; the message names the key."""


class UnstableTimeStepError(RigConfigError):
    """The time step exceeds the stable share of the Rayleigh critical step."""


class EngineMissingError(ToolError):
    """LAMMPS or its MPI launcher is not installed where the rig looks for it."""


class SimulationFailedError(ToolError):
    """A case's LAMMPS run ended without a usable result (crashed, lost particles)."""
