"""The forces on the rollers of one idler station around the pipe: what each roller carries
of the belt's forming, the material and the overlap.

Roller k at angle theta_k (rad) carries

    F_k = B_k + M (1 + e cos(theta_k - psi)) (1 + kappa L(theta_k - phi)) + m_k      (N)

- B_k: its forming force, the belt's own stiffness pressing it closed (N; what tare sees
  with the belt running empty);
- M: the material's lateral force on one roller (N), axisymmetric in the vertical section
  (Janssen); e (1) and psi (rad): an eccentric fill, more material towards psi;
- kappa: the overlap's gain (1): where the double belt is stiffer it passes more of the
  material's pressure to the roller, kappa M more, spread by the lobe
  L(delta) = cos^2(n delta / 4) for |delta| < 2 pi / n, else 0, around the overlap's angle
  phi: all of it on a roller the overlap sits on, shared between two it sits between, in
  total always kappa M (the lobes of neighbours sum to 1). With the belt empty (M = 0) the
  overlap adds nothing: tare sees the forming forces alone;
- m_k: a misset roller's excess (N): +m on it, -m on the roller opposite, which the belt
  then presses less.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

__all__ = ["IdlerRing", "overlap_lobe", "ring_forces"]

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class IdlerRing:
    """The station's rollers: their angles (rad, in order around the ring, evenly spaced),
    forming forces (N), the overlap's gain (1) and its angle when the belt runs right (rad).
    """

    angles: tuple[float, ...]
    forming_forces: tuple[float, ...]
    overlap_gain: float
    overlap_angle: float

    @classmethod
    def evenly_spaced(
        cls, forming_forces: tuple[float, ...], overlap_gain: float, overlap_angle: float
    ) -> IdlerRing:
        """Rollers 2 pi / n apart from angle 0."""
        n = len(forming_forces)
        angles = tuple(2.0 * math.pi * k / n for k in range(n))
        return cls(angles, forming_forces, overlap_gain, overlap_angle)

    @property
    def rollers(self) -> int:
        """How many rollers the ring has."""
        return len(self.angles)

    def opposite(self, roller: int) -> int | None:
        """The roller across the ring (None for an odd count: none is opposite)."""
        return None if self.rollers % 2 else (roller + self.rollers // 2) % self.rollers


def overlap_lobe(delta: FloatArray, rollers: int) -> FloatArray:
    """L(delta) (1) of the module's equation, for angles ``delta`` (rad) from the overlap."""
    wrapped = np.remainder(delta + math.pi, 2.0 * math.pi) - math.pi
    lobe = np.cos(rollers * wrapped / 4.0) ** 2
    return np.where(np.abs(wrapped) < 2.0 * math.pi / rollers, lobe, 0.0)


def ring_forces(
    ring: IdlerRing,
    material: FloatArray,
    overlap_angle: FloatArray,
    *,
    eccentricity: FloatArray | None = None,
    eccentric_angle: float = 0.0,
    misset: FloatArray | None = None,
) -> FloatArray:
    """F_k (N) at each of T moments: ``material`` M (N) and ``overlap_angle`` phi (rad) are
    T values; ``eccentricity`` e (1, T values, default 0) towards ``eccentric_angle`` (rad);
    ``misset`` (T x n, N) each roller's misset excess. Returns T x n.
    """
    angles = np.asarray(ring.angles)
    forming = np.asarray(ring.forming_forces)
    shape = (material.shape[0], ring.rollers)
    share = (
        1.0
        if eccentricity is None
        else 1.0 + eccentricity[:, np.newaxis] * np.cos(angles - eccentric_angle)
    )
    lobe = overlap_lobe(angles[np.newaxis, :] - overlap_angle[:, np.newaxis], ring.rollers)
    forces = forming + material[:, np.newaxis] * share * (1.0 + ring.overlap_gain * lobe)
    forces = forces * np.ones(shape)
    if misset is not None:
        forces += misset
    return forces
