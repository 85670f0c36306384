"""The calibrated lateral-force predictor the ``lateral_force_model`` node runs.

Derivation, from the study's equations (numbered as in the study; README, "The model"):

1. Eq. 12 says the lateral stress grows with particle size as d^(3-Q). That power comes
   from the fractal count N(d) = K d^(-Q) (eq. 9) times the particle volume (pi/6) d^3
   (eq. 10-11). K has no value of its own: it scales with the amount of material in the
   section. Per metre of tube that amount is the material cross-section
   m_dot / (rho v) = phi A_tube, so K, and with it the force, is proportional to the fill
   ratio phi (``fill.py``). This is where feed rate and belt speed enter.
2. d^(3-Q) needs a length scale to be a number; the tube's inner diameter D1 is the one the
   particles are counted in, so the size term is (d / D1)^(3-Q).
3. Eq. 12's magnitude, like eq. 8's deep-column limit, rests on 1 / (f2 L2 - f1 L1), which
   is negative for coal on rubber (f2 = 0.5 on the outer perimeter against f1 = 0.6 on the
   inner one: pi (t - 0.025) m for a belt t thick), so neither is used (nor implemented).
   The stress scale is taken instead from eq. 7 at the filling height h,
   sigma_c(h) = rho g n h / mu x (1 - exp(-a' h)) / (a' h), which stays finite for either
   sign of a' and carries the dependence on friction (n, eq. 2; a', eq. 5-6), density,
   geometry and the column's motion (mu, eq. 4, with a_v = (k_g - 1) g).
4. Eq. 12's moisture term 1 / (1 - W) is kept.
5. Force on the gauge = stress x an effective area that scales with D1^2 times a constant of
   the installation (where the gauge sits, how the belt carries the load); that constant
   and everything eq. 12's prefactor leaves unexplained are one dimensionless scale C.

Result:  F = C phi D1^2 sigma_c(h) (d / D1)^(3-Q) / (1 - W)   [N]

with C and Q fitted to measured (or simulated) forces by ``calibration.py``.

Assumptions: the force is proportional to the material in the section, also beyond a full
tube (phi > 1, which the fill-ratio limit flags as overfeed); the friction ordering of eq. 2
is an explicit choice (:class:`FrictionOrdering`); the gauge sees a fixed share of the
lateral stress; Q is a property of the material, not of the feed rate.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.physics.fill import fill_ratio
from pipe_conveyor_monitor.physics.janssen import (
    acceleration_from_dynamic_coefficient,
    collapse_coefficient,
    janssen_coefficient,
    lateral_stress,
    stress_ratio,
    wall_friction_balance,
)
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.validation import (
    finite_result,
    require_fractal_dimension,
    require_moisture_fraction,
    require_positive,
)

__all__ = ["LateralForceModel"]

FloatArray = npt.NDArray[np.float64]


class LateralForceModel:
    """F = C phi D1^2 sigma_c(h) (d / D1)^(3-Q) / (1 - W), vectorised over the feed.

    Construction checks the parameters and raises the named ModelDomainError of the first
    defect it meets, so that a model that exists can predict.
    """

    def __init__(self, parameters: ModelParameters) -> None:
        p = parameters
        require_fractal_dimension(p.fractal_dimension)
        require_positive("scale C", p.scale)
        require_positive("filling height h", p.filling_height, "m")
        require_positive("bulk density", p.bulk_density, "kg/m^3")
        moisture = require_moisture_fraction(p.moisture_fraction)
        n = stress_ratio(p.material_friction, p.belt_friction, ordering=p.friction_ordering)
        balance = wall_friction_balance(
            p.material_friction, p.belt_friction, p.inner_diameter, p.belt_thickness
        )
        mu = collapse_coefficient(
            acceleration_from_dynamic_coefficient(p.dynamic_coefficient), p.filling_height
        )
        a_prime = janssen_coefficient(balance, n, p.inner_diameter)
        stress = lateral_stress(p.filling_height, p.bulk_density, n, mu, a_prime)
        self._parameters = parameters
        self._force_per_fill = float(p.inner_diameter**2 * stress / (1.0 - moisture))

    def fill_ratio(self, mass_flow: npt.ArrayLike, belt_speed: npt.ArrayLike) -> FloatArray:
        """Fill ratio phi for ``mass_flow`` (kg/s) at ``belt_speed`` (m/s), dimensionless."""
        return fill_ratio(
            mass_flow,
            bulk_density=self._parameters.bulk_density,
            belt_speed=belt_speed,
            inner_diameter=self._parameters.inner_diameter,
        )

    def load_factor(self, mass_flow: npt.ArrayLike, belt_speed: npt.ArrayLike) -> FloatArray:
        """Load factor phi D1^2 sigma_c(h) / (1 - W), in N: the part of the prediction that
        neither C nor Q touches (what calibration fits against).
        """
        fill = self.fill_ratio(mass_flow, belt_speed)
        return finite_result("load factor", lambda: fill * self._force_per_fill)

    def size_term(self, particle_size: npt.ArrayLike, fractal_dimension: float) -> FloatArray:
        """(d / D1)^(3-Q), dimensionless, for ``particle_size`` d in m."""
        d = require_positive("particle size d", particle_size, "m")
        q = float(require_fractal_dimension(fractal_dimension))
        return finite_result(
            "size term", lambda: (d / self._parameters.inner_diameter) ** (3.0 - q)
        )

    def predict(
        self,
        particle_size: npt.ArrayLike,
        mass_flow: npt.ArrayLike,
        belt_speed: npt.ArrayLike,
    ) -> FloatArray:
        """Predicted lateral force on the gauge, N, for particle size (m), mass flow (kg/s)
        and belt speed (m/s); arrays broadcast.

        Raises:
            NonPhysicalInputError: size <= 0, mass flow < 0, speed <= 0 (or non-finite).
            NonFiniteResultError: the inputs are finite but the force overflows.
        """
        size = self.size_term(particle_size, self._parameters.fractal_dimension)
        load = self.load_factor(mass_flow, belt_speed)
        return finite_result(
            "predicted lateral force", lambda: self._parameters.scale * load * size
        )
