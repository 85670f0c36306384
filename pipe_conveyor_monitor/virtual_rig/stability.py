"""Whether an explicit DEM time step is stable: the Rayleigh critical step of the smallest
sphere, and the share of it a step may take.
"""

from __future__ import annotations

import dataclasses
import math

from pipe_conveyor_monitor.virtual_rig.config import Contact, RigConfig
from pipe_conveyor_monitor.virtual_rig.errors import UnstableTimeStepError

__all__ = ["STABLE_SHARE", "StepCheck", "check_time_step", "rayleigh_time_step"]

STABLE_SHARE = 0.3
"""The longest stable step as a share of the Rayleigh step (the usual DEM rule is 0.2-0.4:
Rayleigh waves carry most of the energy between contacts)."""


def rayleigh_time_step(radius: float, density: float, material: Contact) -> float:
    """t_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), s: the time a Rayleigh wave takes
    to cross a sphere of radius ``radius`` (m) of ``density`` (kg/m^3) and the material's
    shear modulus G (Pa) and Poisson ratio nu.
    """
    return (
        math.pi
        * radius
        * math.sqrt(density / material.shear_modulus)
        / (0.1631 * material.poisson_ratio + 0.8766)
    )


@dataclasses.dataclass(frozen=True)
class StepCheck:
    """The step (s), the critical step of the material as simulated (s) and their ratio."""

    step: float
    critical_step: float

    @property
    def share(self) -> float:
        """Step / critical step."""
        return self.step / self.critical_step


def check_time_step(config: RigConfig) -> StepCheck:
    """The step against the smallest sphere of every case, the material as simulated.

    Raises:
        UnstableTimeStepError: the step exceeds :data:`STABLE_SHARE` of the critical step;
            the message says which step would be stable, and that a softened shear modulus
            is the other way (which changes the physics and is recorded in every output).
    """
    smallest = min(case.smallest_diameter for case in config.cases)
    material = config.simulated_material
    check = StepCheck(
        config.timing.step, rayleigh_time_step(smallest / 2.0, config.density, material)
    )
    if check.share > STABLE_SHARE:
        hint = (
            "or soften it further"
            if config.softened_shear_modulus is not None
            else "or choose stiffness_scaling.shear_modulus (a softer material, recorded in "
            "every output)"
        )
        raise UnstableTimeStepError(
            f"time.step {check.step:.3g} s is {check.share:.3g} x the Rayleigh critical step "
            f"{check.critical_step:.3g} s of a {smallest * 1e3:g} mm sphere at shear modulus "
            f"{material.shear_modulus:.3g} Pa; a stable step is at most "
            f"{STABLE_SHARE * check.critical_step:.3g} s ({STABLE_SHARE:g} x critical): "
            f"shorten it, {hint}"
        )
    return check
