"""How the planar verdicts C1–C4 move with the start configuration and the base model.

The paper gives no start heading or posture, and the verdicts depend on them: from the default
start (heading π/2, elbow up) the whole first rectangle lies within the arm's reach; from a heading
near 0 with the elbow down, waypoints 3 and 4 lie beyond it; from q = 0 the path begins with an
approach segment. :func:`sensitivity_table` runs the paper's five simulations for every start ×
base model and reports each cell's verdicts and numbers, with the default cell marked, and beside
them the paper's one comparable figure: MPP's base displacement at step 250 (Fig. 4b: "down the
y-axis by about −0.5").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mm_phri_env.exceptions import UnknownNameError
from mm_phri_env.paper.claims import evaluate_claims
from mm_phri_env.paper.runs import PAPER_METHODS, run_method

#: The starts compared: name → (description, environment keyword arguments).
STARTS: dict[str, tuple[str, dict[str, Any]]] = {
    "heading-pi/2-elbow-up": ("platform at the origin, arm elbow up on the first point, heading "
                              "π/2 (the default)", {}),
    "heading-0-elbow-down": ("platform at the origin, arm elbow down on the first point, heading 0",
                             {"task_kwargs": {"orientation": 0.0, "elbow": "down"}}),
    "zero-approach": ("q = 0 (straight arm along +y), an approach segment to the first point",
                      {"start": "zero"}),
}
BASE_MODELS = ("ideal", "lagged")
DEFAULT_CELL = ("heading-pi/2-elbow-up", "lagged")
#: The paper's comparable figure (Fig. 4b, MPP at step 250).
PAPER_MPP_DISPLACEMENT_250 = {"dy": -0.5, "text": "the manipulator's base moves down the y-axis "
                                                  "by about -0.5 (Fig. 4b, MPP, step 250)"}
SNAPSHOT_STEP = 250


def sensitivity_table(
    operator_factory: Callable[[], Any],
    starts: Sequence[str] = tuple(STARTS),
    base_models: Sequence[str] = BASE_MODELS,
    seed: int = 0,
    methods: Sequence[str] = PAPER_METHODS,
) -> list[dict[str, Any]]:
    """Run the paper's simulations per start × base model and evaluate C1–C4 in each cell.

    Args:
        operator_factory: Makes a fresh simulated operator per run (e.g. ``TrajectoryOperator``).
        starts: Names from :data:`STARTS`.
        base_models: Base model names.
        seed: Seed of every run.
        methods: The resolver presets run in each cell.

    Returns:
        One dict per cell: ``start``, ``start_description``, ``base_model``, ``default``,
        ``claims`` (the :func:`evaluate_claims` result), ``mpp_displacement_250`` (dx, dy and norm of
        MPP's platform displacement at step 250 [m]) and ``runs`` (each run's outcome).

    Raises:
        UnknownNameError: on an unknown start.
    """
    cells = []
    for start in starts:
        if start not in STARTS:
            raise UnknownNameError("start", start, STARTS)
        description, kwargs = STARTS[start]
        for base in base_models:
            env_kwargs = {**kwargs, "base_model": base}
            logs, outcomes = {}, {}
            for method in methods:
                run = run_method(method, operator_factory(), seed=seed, env_kwargs=env_kwargs)
                logs[method], outcomes[method] = run.log, run.outcome
            displacement = None
            if "mpp" in logs and logs["mpp"].n_steps > SNAPSHOT_STEP:
                q = logs["mpp"].q  # planar joint order: platform_y, platform_x
                dy, dx = (q[SNAPSHOT_STEP, :2] - q[0, :2]).tolist()
                displacement = {"dx": dx, "dy": dy, "norm": float(np.hypot(dx, dy))}
            cells.append({
                "start": start, "start_description": description, "base_model": base,
                "default": (start, base) == DEFAULT_CELL, "claims": evaluate_claims(logs),
                "mpp_displacement_250": displacement, "runs": outcomes,
            })
    return cells


def sensitivity_markdown(cells: Sequence[dict[str, Any]]) -> str:
    """The table as Markdown: one row per cell, the verdicts and the key number of each claim."""
    lines = ["| start | base | C1: P1(PG)/P1(MPP) | C2: ρ(m, v_p) | C3: median m at PG-Exp2 peaks "
             "| C4: first-half m dyn − simple | MPP base shift at step 250 [m] (paper: Δy ≈ −0.5) |",
             "|---|---|---|---|---|---|---|"]

    def verdict(c: dict[str, Any], claim: str, key: str, fmt: str = "{:.3g}") -> str:
        entry = c["claims"][claim]
        v = entry["measured"].get(key)
        return f"{'holds' if entry['holds'] else 'fails'} ({'n/a' if v is None else fmt.format(v)})"

    for c in cells:
        c4 = c["claims"]["C4"]["measured"]
        d1, s1 = c4.get("mean_m_first_half_dynamic"), c4.get("mean_m_first_half_simple")
        diff = None if d1 is None or s1 is None else d1 - s1
        c4_text = (f"{'holds' if c['claims']['C4']['holds'] else 'fails'} "
                   f"({'n/a' if diff is None else f'{diff:+.3g}'})")
        d = c["mpp_displacement_250"]
        shift = "n/a" if d is None else f"Δx {d['dx']:+.2f}, Δy {d['dy']:+.2f}"
        name = f"**{c['start']}** (default)" if c["default"] else c["start"]
        lines.append(
            f"| {name} | {c['base_model']} | {verdict(c, 'C1', 'P1_pg_exp1_over_P1_mpp')} | "
            f"{verdict(c, 'C2', 'spearman_rho_m_platform_speed')} | "
            f"{verdict(c, 'C3', 'm_at_peak_platform_speed_pg_exp2')} | {c4_text} | {shift} |")
    return "\n".join(lines) + "\n"
