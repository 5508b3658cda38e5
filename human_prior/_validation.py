"""Input checks shared by the public functions: every bad input becomes a ValueError that names
the argument and what is wrong with it, so no NaN can leak out of the model."""

from __future__ import annotations

import numpy as np

SYMMETRY_RTOL = 1e-6


def as_finite(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a float array, refusing NaN and infinities."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric, got {value!r}") from error
    if not np.all(np.isfinite(array)):
        bad = array[~np.isfinite(array)].ravel()[0]
        raise ValueError(f"{name} must be finite, found {bad}")
    return array


def as_vectors(name: str, value: object) -> np.ndarray:
    """A batch of 3-vectors, shape ``(..., 3)``."""
    array = as_finite(name, value)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {array.shape}")
    return array


def as_matrices(name: str, value: object) -> np.ndarray:
    """A batch of symmetric 3x3 matrices, shape ``(..., 3, 3)``."""
    array = as_finite(name, value)
    if array.ndim < 2 or array.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3), got {array.shape}")
    asymmetry = np.abs(array - np.swapaxes(array, -1, -2)).max(initial=0.0)
    scale = np.abs(array).max(initial=0.0)
    if asymmetry > SYMMETRY_RTOL * max(scale, 1.0):
        raise ValueError(f"{name} must be symmetric, asymmetry {asymmetry:.3g}")
    return array


def as_activation(name: str, value: object) -> np.ndarray:
    """Muscle activation as a fraction of MVC, in [0, 1]."""
    array = as_finite(name, value)
    if array.size and (array.min() < 0.0 or array.max() > 1.0):
        bad = array[(array < 0.0) | (array > 1.0)].ravel()[0]
        raise ValueError(f"{name} must lie in [0, 1] (fraction of MVC), found {bad}")
    return array


def positive_scalar(name: str, value: object) -> float:
    number = float(as_finite(name, value))
    if number <= 0.0:
        raise ValueError(f"{name} must be positive, got {number}")
    return number


def positive_values(name: str, value: object) -> float | np.ndarray:
    """A positive number, or an array of them (returned as a float or a float array)."""
    values = as_finite(name, value)
    if values.size == 0 or values.min() <= 0.0:
        raise ValueError(f"{name} must be positive, got {value}")
    return float(values) if values.ndim == 0 else values


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` for ``(..., 3)`` vectors without its generic-axis overhead (the model runs it on
    a few samples per control step as well as on millions at once)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def check_config_ranges(config: object, skip: tuple[str, ...] = (), signed: tuple[str, ...] = ()):
    """The checks a frozen config dataclass of constants and ``(low, high)`` ranges needs: JSON
    lists become tuples (so that configs hash), every value is finite, ranges are ordered, and
    values are non-negative except the fields in ``signed``; ``skip`` fields are the caller's."""
    from dataclasses import MISSING, fields

    cls = type(config).__name__
    for item in fields(config):
        value = getattr(config, item.name)
        if isinstance(value, list):
            value = tuple(value)
            object.__setattr__(config, item.name, value)
        if item.name in skip:
            continue
        try:
            values = np.atleast_1d(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(f"{cls}.{item.name} must be numbers, got {value!r}") from None
        if isinstance(value, bool):
            raise ValueError(f"{cls}.{item.name} must be numbers, got {value!r}")
        if not np.all(np.isfinite(values)) or (item.name not in signed and np.any(values < 0)):
            sign = "" if item.name in signed else " and >= 0"
            raise ValueError(f"{cls}.{item.name} must be finite{sign}, got {value}")
        default = (
            np.atleast_1d(np.asarray(item.default, dtype=float))
            if item.default is not MISSING
            else values
        )
        if values.size != default.size:  # a range given as one number, or the other way round
            kind = {1: "a number", 2: "a (low, high) range"}.get(
                default.size, f"{default.size} numbers"
            )
            raise ValueError(f"{cls}.{item.name} must be {kind}, got {value}")
        if values.size == 2 and not values[0] <= values[1]:
            raise ValueError(f"{cls}.{item.name} must be a (low, high) range, got {value}")
