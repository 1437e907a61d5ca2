"""Input checks shared by the public entry points (one place, so every message reads the same)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mm_phri_env.exceptions import (
    InvalidParameterError,
    InvalidShapeError,
    InvalidTypeError,
    NonFiniteInputError,
)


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


def check_mapping(name: str, value: object, required: tuple[str, ...] = (), hint: str = "") -> None:
    """Check that ``value`` is a dict-like mapping holding every key in ``required``.

    Raises:
        InvalidTypeError: if it is not a mapping.
        InvalidParameterError: naming the missing keys (and ``hint``, e.g. where to get them).
    """
    if not isinstance(value, Mapping):
        raise InvalidTypeError(f"{name} must be a dict, got {type(value).__name__} {value!r:.80}")
    missing = [k for k in required if k not in value]
    if missing:
        raise InvalidParameterError(f"{name} lacks {', '.join(missing)}{'; ' + hint if hint else ''}")


def check_rng(name: str, value: object) -> np.random.Generator:
    """``value`` if it is a numpy Generator, a fresh unseeded one for None.

    Raises:
        InvalidTypeError: for anything else (seed with ``np.random.default_rng(seed)``).
    """
    if value is None:
        return np.random.default_rng()
    if not isinstance(value, np.random.Generator):
        raise InvalidTypeError(
            f"{name} must be a numpy Generator or None (e.g. np.random.default_rng(0)), got {value!r:.80}")
    return value


def check_path(name: str, value: object) -> Path:
    """``value`` as a Path if it is a str or os.PathLike.

    Raises:
        InvalidTypeError: for anything else.
    """
    if isinstance(value, bool) or not isinstance(value, str | os.PathLike):
        raise InvalidTypeError(f"{name} must be a path (str or pathlib.Path), got {value!r:.80}")
    return Path(value)


def check_int(name: str, value: object, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is an integer (not a bool) in [low, high].

    Raises:
        InvalidTypeError: if it is not an integer.
        InvalidParameterError: if it lies outside the range.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidTypeError(f"{name} must be an integer, got {value!r:.80}")
    if value < low or (high is not None and value > high):
        bound = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise InvalidParameterError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def check_rows(name: str, value: object, columns: tuple[str, ...] = ()) -> list:
    """``value`` if it is a list of dicts (study rows) holding ``columns``.

    Raises:
        InvalidTypeError: if it is not a list of dicts.
        InvalidParameterError: naming a missing column.
    """
    if not isinstance(value, list | tuple) or not all(isinstance(r, dict) for r in value):
        raise InvalidTypeError(f"{name} must be a list of row dicts (from run_study), got {value!r:.80}")
    for r in value:
        check_mapping(name + " row", r, columns)
    return list(value)


def refuse_renamed(cls: type, renamed: Mapping[str, str]) -> None:
    """Refuse a subclass that still defines a method under a name the package has retired.

    Every component is advanced by one verb, ``step`` (and its ``step_unchecked`` twin); a
    subclass written for an older name would otherwise be silently bypassed.

    Raises:
        InvalidTypeError: naming the class, the old method and the new one.
    """
    for old, new in renamed.items():
        if old in cls.__dict__:
            raise InvalidTypeError(
                f"{cls.__name__} defines {old}(), which is now called {new}() (every component "
                f"advances by step/step_unchecked): rename the method")
