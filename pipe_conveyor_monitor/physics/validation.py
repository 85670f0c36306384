"""Range checks shared by the physics functions; each raises a named ModelDomainError."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.physics.errors import (
    NonFiniteInputError,
    NonFiniteResultError,
    NonPhysicalInputError,
)

__all__ = [
    "finite_result",
    "require_finite",
    "require_fractal_dimension",
    "require_in_range",
    "require_moisture_fraction",
    "require_non_negative",
    "require_positive",
]

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]


def require_finite(name: str, value: ArrayLike) -> FloatArray:
    """Return ``value`` as a float array, raising NonFiniteInputError if any element is NaN/inf."""
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise NonFiniteInputError(f"{name} must be finite, got {_show(array)}")
    return array


def require_positive(name: str, value: ArrayLike, unit: str = "") -> FloatArray:
    """Return ``value`` as a finite float array whose elements are all > 0."""
    array = require_finite(name, value)
    if np.any(array <= 0.0):
        raise NonPhysicalInputError(f"{name} must be > 0{_unit(unit)}, got {_show(array)}")
    return array


def require_non_negative(name: str, value: ArrayLike, unit: str = "") -> FloatArray:
    """Return ``value`` as a finite float array whose elements are all >= 0."""
    array = require_finite(name, value)
    if np.any(array < 0.0):
        raise NonPhysicalInputError(f"{name} must be >= 0{_unit(unit)}, got {_show(array)}")
    return array


def require_in_range(
    name: str,
    value: ArrayLike,
    low: float,
    high: float,
    *,
    low_inclusive: bool,
    high_inclusive: bool,
    unit: str = "",
) -> FloatArray:
    """Return ``value`` as a finite float array inside the given interval."""
    array = require_finite(name, value)
    above_low = array >= low if low_inclusive else array > low
    below_high = array <= high if high_inclusive else array < high
    if not np.all(above_low & below_high):
        interval = (
            f"{'[' if low_inclusive else '('}{low:g}, {high:g}{']' if high_inclusive else ')'}"
        )
        raise NonPhysicalInputError(
            f"{name} must lie in {interval}{_unit(unit)}, got {_show(array)}"
        )
    return array


def finite_result(name: str, compute: Callable[[], ArrayLike]) -> FloatArray:
    """``compute()`` as a float array, evaluated without overflow warnings; raises
    NonFiniteResultError naming ``name`` if any element came out NaN or infinite.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        result = np.asarray(compute(), dtype=np.float64)
    if not np.all(np.isfinite(result)):
        raise NonFiniteResultError(f"{name} is not finite ({_show(result)}): it overflowed")
    return result


def require_fractal_dimension(value: ArrayLike) -> FloatArray:
    """Q, the fractal dimension of the crushed material, as a float array; raises
    NonPhysicalInputError unless 2 < Q < 3.
    """
    return require_in_range(
        "fractal dimension Q", value, 2.0, 3.0, low_inclusive=False, high_inclusive=False
    )


def require_moisture_fraction(value: ArrayLike) -> FloatArray:
    """W, the moisture mass fraction, as a float array; raises NonPhysicalInputError unless
    0 <= W < 1.
    """
    return require_in_range(
        "moisture fraction W", value, 0.0, 1.0, low_inclusive=True, high_inclusive=False
    )


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _show(array: FloatArray) -> str:
    return f"{float(array):g}" if array.ndim == 0 else np.array2string(array, threshold=8)
