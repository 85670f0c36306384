"""The model's defect regimes and non-physical inputs, one exception class each.

Every class derives from :class:`ModelDomainError`, so a caller that only needs to know
"the model cannot predict here" catches that one; the class name says which defect it is
and the message carries the offending values.
"""

from __future__ import annotations

__all__ = [
    "ModelDomainError",
    "NegativeRadicandError",
    "NonFiniteInputError",
    "NonFiniteResultError",
    "NonPhysicalInputError",
]


class ModelDomainError(ValueError):
    """The lateral-force model is asked to predict outside the domain where it is defined."""


class NegativeRadicandError(ModelDomainError):
    """Eq. 2: the radicand under the inner square root of the stress ratio n is negative."""


class NonPhysicalInputError(ModelDomainError):
    """An input lies outside its physical range (size <= 0, Q outside (2, 3), ...)."""


class NonFiniteInputError(NonPhysicalInputError):
    """An input is NaN or infinite."""


class NonFiniteResultError(ModelDomainError):
    """Every input is finite, the result is not: the computation overflowed."""
