"""Analysis of paper-reproduction runs: the log format, the paper's figures and the claims verdict."""

from mm_phri_env.paper.claims import claims_markdown, evaluate_claims, write_claims_json
from mm_phri_env.paper.figures import (
    figure2_activation,
    figure4_snapshots,
    figure6_velocities,
    figure7_manipulability,
)
from mm_phri_env.paper.logs import METHODS, RunLog, half_masks, load_logs, load_npz, save_logs

__all__ = [
    "METHODS",
    "RunLog",
    "claims_markdown",
    "evaluate_claims",
    "figure2_activation",
    "figure4_snapshots",
    "figure6_velocities",
    "figure7_manipulability",
    "half_masks",
    "load_logs",
    "load_npz",
    "save_logs",
    "write_claims_json",
]
