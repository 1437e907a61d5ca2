"""Named resolver configurations: the paper's experiments (Table 1) and the MPP baseline."""

from __future__ import annotations

import inspect
from typing import Any

from mm_phri_env.exceptions import InvalidParameterError
from mm_phri_env.kinematics.robots import Robot
from mm_phri_env.redundancy.base import Resolver
from mm_phri_env.redundancy.projected_gradient import ProjectedGradient
from mm_phri_env.redundancy.pseudoinverse import Pseudoinverse

#: preset name → (resolver class, keyword arguments). β and τ are Table 1 of the paper.
PRESETS: dict[str, tuple[type[Resolver], dict[str, Any]]] = {
    "mpp": (Pseudoinverse, {}),
    "pg-exp1": (ProjectedGradient, {"beta": 0.3, "tau": 0.7, "secondary": "simple"}),
    "pg-exp2": (ProjectedGradient, {"beta": 0.66, "tau": 0.4, "secondary": "simple"}),
    "pg-exp3-simple": (ProjectedGradient, {"beta": 0.77, "tau": 0.1, "secondary": "simple"}),
    "pg-exp3-dynamic": (ProjectedGradient, {"beta": 0.77, "tau": 0.1, "secondary": "dynamic"}),
    "pg-physical": (ProjectedGradient, {"beta": 0.07, "tau": 0.2, "secondary": "simple"}),
}


def preset_names() -> tuple[str, ...]:
    """The valid preset names."""
    return tuple(PRESETS)


def make_resolver(name: str, robot: Robot, **overrides: Any) -> Resolver:
    """Build a resolver from a preset, with keyword overrides.

    Args:
        name: One of :func:`preset_names` (``mpp``, ``pg-exp1``, ``pg-exp2``, ``pg-exp3-simple``,
            ``pg-exp3-dynamic``, ``pg-physical``).
        robot: The kinematic model.
        **overrides: Constructor arguments of the preset's class, e.g. ``secondary_gain=0.5`` or
            ``limit_speed=True``.

    Returns:
        The resolver.

    Raises:
        UnknownNameError: if ``name`` is not a preset (the message lists them).
        InvalidParameterError: if an override is not an argument of the preset's class, or is out of
            range.
    """
    from mm_phri_env.exceptions import check_instance, check_name

    check_name("resolver preset", name, PRESETS)
    check_instance("robot", robot, Robot, "a Robot (e.g. planar_2p3r())")
    cls, kwargs = PRESETS[name]
    valid = tuple(p for p in inspect.signature(cls.__init__).parameters if p not in ("self", "robot"))
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise InvalidParameterError(
            f"preset {name!r} ({cls.__name__}) takes no option(s) {', '.join(unknown)}; "
            f"valid: {', '.join(valid)}"
        )
    return cls(robot, **{**kwargs, **overrides})
