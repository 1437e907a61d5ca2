"""Input checks shared by the public entry points (one place, so every message reads the same)."""

from __future__ import annotations

import numpy as np

from mm_phri_env.exceptions import InvalidShapeError, NonFiniteInputError


def as_vectors(name: str, value: object, size: int) -> np.ndarray:
    """Return ``value`` as a float64 array whose last axis has length ``size``.

    Raises:
        InvalidShapeError: if the array is 0-d or its last axis is not ``size`` long.
        NonFiniteInputError: if any entry is NaN or inf.
    """
    arr = np.asarray(value, dtype=np.float64)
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
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0 and broadcast:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InvalidShapeError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(f"{name} contains NaN or inf: {arr!r}")
    return arr
