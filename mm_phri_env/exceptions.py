"""Exceptions raised by mm-phri-env.

Every error the package raises for bad user input derives from :class:`MMPhriError`, so callers can
catch the whole family at once. Messages name the offending value and, where there is a finite set,
the valid choices.
"""

from __future__ import annotations

from collections.abc import Iterable


class MMPhriError(Exception):
    """Base class of every error raised by mm-phri-env."""


class InvalidParameterError(MMPhriError, ValueError):
    """A configuration value (gain, mass, time constant, ...) is outside its valid range."""


class InvalidShapeError(MMPhriError, ValueError):
    """An array argument has the wrong shape."""


class NonFiniteInputError(MMPhriError, ValueError):
    """An array argument contains NaN or inf."""


class UnknownNameError(MMPhriError, KeyError):
    """A name (preset, task, robot, option) is not one of the valid choices."""

    def __init__(self, kind: str, name: object, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(sorted(valid))
        super().__init__(f"unknown {kind} {name!r}; valid choices: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would otherwise quote the whole message
        return str(self.args[0])


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0.

    Raises:
        InvalidParameterError: if ``value`` is not finite or not positive.
    """
    v = float(value)
    if not (v > 0.0 and v < float("inf")):
        raise InvalidParameterError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def check_nonnegative(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and >= 0.

    Raises:
        InvalidParameterError: if ``value`` is not finite or negative.
    """
    v = float(value)
    if not (v >= 0.0 and v < float("inf")):
        raise InvalidParameterError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def check_open_unit(name: str, value: float) -> float:
    """Return ``value`` as a float if it lies in the open interval (0, 1).

    Raises:
        InvalidParameterError: if ``value`` is outside (0, 1).
    """
    v = float(value)
    if not (0.0 < v < 1.0):
        raise InvalidParameterError(f"{name} must lie in the open interval (0, 1), got {value!r}")
    return v
