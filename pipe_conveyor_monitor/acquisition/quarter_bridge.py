"""Quarter-bridge (type I) strain gauge: bridge output to strain.

With Vr = (Vout / Vex)_loaded - (Vout / Vex)_unloaded (dimensionless voltage ratio),
strain = -4 Vr / (GF (1 + 2 Vr)) x (1 + R_lead / R_gauge)   (dimensionless, m/m).

The sources deliver Vout / Vex as read; the unloaded bridge's own imbalance is then part of
the strain and is removed with the other zero offsets by the tare (exact to first order in
the imbalance, which a bridge transmitter keeps small).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError
from pipe_conveyor_monitor.core.settings import setting

__all__ = ["QuarterBridge"]

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True, kw_only=True)
class QuarterBridge:
    """A quarter bridge with one active gauge.

    Defaults: the study rig's 120 ohm gauges; gauge factor 2.0 (foil gauges; the study
    does not state it).
    """

    gauge_factor: float = setting(2.0, "GF, gauge factor", "1", 0.5, 10.0)
    gauge_resistance: float = setting(120.0, "R_gauge, gauge resistance", "ohm", 1.0, 100000.0)
    lead_resistance: float = setting(
        0.0, "R_lead, resistance of one lead wire (in series with the gauge)", "ohm", 0.0, 1000.0
    )

    def __post_init__(self) -> None:
        for name in ("gauge_factor", "gauge_resistance"):
            if not getattr(self, name) > 0.0:
                raise ChainSettingsError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not self.lead_resistance >= 0.0:
            raise ChainSettingsError(
                f"lead_resistance must be >= 0 ohm, got {self.lead_resistance!r}"
            )

    def strain(self, ratio: npt.ArrayLike) -> FloatArray:
        """Strain (m/m) from the voltage ratio Vr; non-finite Vr stays non-finite, and Vr =
        -0.5 (where the equation divides by zero) gives a non-finite strain, not a warning.
        """
        vr = np.asarray(ratio, dtype=np.float64)
        lead_correction = 1.0 + self.lead_resistance / self.gauge_resistance
        denominator = 2.0 * vr  # GF (1 + 2 Vr), in place: blocks are large and frequent
        denominator += 1.0
        denominator *= self.gauge_factor
        strain = vr * (-4.0 * lead_correction)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # Vr = -0.5: inf
            strain /= denominator
        return strain

    def ratio(self, strain: npt.ArrayLike) -> FloatArray:
        """The inverse of :meth:`strain`: Vr = -GF e / (4 + 2 GF e),
        with e = strain / (1 + R_lead / R_gauge).
        """
        gf_strain = (
            self.gauge_factor
            * np.asarray(strain, dtype=np.float64)
            / (1.0 + self.lead_resistance / self.gauge_resistance)
        )
        return np.asarray(-gf_strain / (4.0 + 2.0 * gf_strain), dtype=np.float64)
