"""The interface every simulated operator implements."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Operator(Protocol):
    """A simulated person: a normalised wrench for each observation.

    ``reset`` is called with the ``info`` of ``env.reset`` joined with the episode's
    (``envs.episode_info(env, info)``: the intended path, the admittance parameters, the wrench
    scale and the control period) and an explicit random generator; ``act`` is called once per
    step.
    """

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Prepare for a new episode."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The action (normalised wrench) for this step."""
