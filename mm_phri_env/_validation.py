"""Input checks shared by the public entry points (one place, so every message reads the same)."""

from __future__ import annotations

import numpy as np

from mm_phri_env.exceptions import InvalidShapeError, InvalidTypeError, NonFiniteInputError


def as_real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array if it holds real numbers (no strings, bools, complex or None).

    Raises:
        InvalidTypeError: naming the parameter and what it got.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(np.float64, copy=False)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise InvalidTypeError(f"{name} must be an array of real numbers, got {value!r}") from err
    if arr.dtype.kind not in "iuf":
        raise InvalidTypeError(
            f"{name} must be an array of real numbers, got {value!r} (dtype {arr.dtype})")
    return arr.astype(np.float64, copy=False)


def as_vectors(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a float64 array whose last axis has length ``size``.

    Raises:
        InvalidTypeError: if it does not hold real numbers.
        InvalidShapeError: if the array is 0-d or its last axis is not ``size`` long.
        NonFiniteInputError: if any entry is NaN or inf.
    """
    arr = as_real_array(name, value)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise InvalidShapeError(
            f"{name} must have shape (..., {size}), got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{name} contains NaN or inf: {arr!r}")
    return arr


def as_fixed(name: str, value: object, size: int, *, broadcast: bool = True) -> np.ndarray:
    """Return a finite float64 vector of length ``size`` (a scalar is broadcast when allowed).

    Raises:
        InvalidShapeError: if the value cannot be read as ``(size,)``.
        NonFiniteInputError: if any entry is NaN or inf.
    """
    arr = as_real_array(name, value)
    if arr.ndim == 0 and broadcast:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InvalidShapeError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{name} contains NaN or inf: {arr!r}")
    return arr
