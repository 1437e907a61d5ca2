"""Base models by name, and :func:`make_base_model`, which builds one from a short specification.

Apart from :mod:`mm_phri_env.sim.base_models` so that the models (the swerve one in its own
module, on top of :class:`~mm_phri_env.sim.base_models.BaseModel`) never import each other.
"""

from __future__ import annotations

from collections.abc import Mapping

from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError
from mm_phri_env.sim.base_models import BaseModel, BaseModelSpec, IdealBase, LaggedBase
from mm_phri_env.sim.swerve import SwerveBase

BASE_MODELS: dict[str, type[BaseModel]] = {"ideal": IdealBase, "lagged": LaggedBase,
                                           "swerve": SwerveBase}
"""Base models by name."""


def make_base_model(spec: BaseModelSpec = None) -> BaseModel:
    """Build a base model from a short specification.

    Args:
        spec: None or ``"ideal"`` (:class:`IdealBase`), ``"lagged"`` (:class:`LaggedBase` with its
            defaults), ``"swerve"`` (:class:`~mm_phri_env.sim.swerve.SwerveBase` with its
            defaults), a :class:`BaseModel` (returned as is) or a mapping with a ``"kind"`` key and
            the constructor's keyword arguments, e.g.
            ``{"kind": "lagged", "time_constant": 0.2, "slip_std": 0.05}``.

    Returns:
        The base model.

    Raises:
        UnknownNameError: on an unknown kind.
        InvalidParameterError: on a spec of another type, a mapping without ``"kind"``, arguments
            the model does not take, or out-of-range values.
    """
    if spec is None:
        return IdealBase()
    if isinstance(spec, BaseModel):
        return spec
    kind: object
    if isinstance(spec, str):
        kind, kwargs = spec, {}
    elif isinstance(spec, Mapping):
        if "kind" not in spec:
            raise InvalidParameterError(f"a base model mapping needs a 'kind' key, got {dict(spec)!r}")
        kwargs = {k: v for k, v in spec.items() if k != "kind"}
        kind = spec["kind"]
    else:
        raise InvalidParameterError(
            f"base model spec must be None, a name, a BaseModel or a mapping, got {spec!r}"
        )
    if not isinstance(kind, str) or kind not in BASE_MODELS:
        raise UnknownNameError("base model", kind, BASE_MODELS)
    try:
        return BASE_MODELS[kind](**kwargs)
    except TypeError as exc:  # unexpected keyword arguments
        raise InvalidParameterError(f"bad arguments for base model {kind!r}: {exc}") from exc
