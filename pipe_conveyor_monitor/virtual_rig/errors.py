"""The virtual rig's errors, under one root the command turns into one line and exit 2."""

from __future__ import annotations

__all__ = [
    "EngineMissingError",
    "RigConfigError",
    "SimulationFailedError",
    "UnstableTimeStepError",
    "VirtualRigError",
]


class VirtualRigError(Exception):
    """The virtual rig cannot do what it was asked; the message says why."""


class RigConfigError(VirtualRigError):
    """The rig's configuration file cannot be used; the message names the key."""


class UnstableTimeStepError(RigConfigError):
    """The time step exceeds the stable share of the Rayleigh critical step."""


class EngineMissingError(VirtualRigError):
    """LAMMPS or its MPI launcher is not installed where the rig looks for it."""


class SimulationFailedError(VirtualRigError):
    """A case's LAMMPS run ended without a usable result (crashed, lost particles)."""
