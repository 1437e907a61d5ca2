"""Draw a training run's learning curves from its TensorBoard logs.

    python scripts/learning_curves.py runs/scratch --out docs/figures/learning_curves.png
    python scripts/learning_curves.py runs/a runs/b --label "lr 3e-4" --label "lr 1e-3" --out curves.png

Two panels against the decisions taken (SB3's timesteps: one per person per decision): success
(SB3's deterministic evaluations on their own seeds, and the rate among the training episodes
that ended lately) and the return per episode (the same two sources).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mm_phri_env.exceptions import InvalidParameterError

TAGS = {"eval/success_rate": "success", "rollout/success_rate": "success",
        "eval/mean_reward": "return", "rollout/ep_rew_mean": "return"}


def read_scalars(run: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each TensorBoard scalar of ``run`` (its ``tb/`` logs, every event file) as (steps, values).

    Raises:
        InvalidParameterError: if ``run`` has no TensorBoard logs.
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted((run / "tb").glob("*/events.out.tfevents.*"))
    if not files:
        raise InvalidParameterError(f"{str(run)!r} has no TensorBoard logs under tb/")
    out: dict[str, list[tuple[int, float]]] = {}
    for f in files:
        acc = EventAccumulator(str(f))
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            out.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    result = {}
    for tag, pts in out.items():
        pts.sort()
        result[tag] = (np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    return result


def main(argv: list[str] | None = None) -> None:
    """Parse arguments and draw."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (train_operator.py --out)")
    parser.add_argument("--label", action="append", default=None,
                        help="a run's label (once per run, in order; default: the folder names)")
    parser.add_argument("--out", type=Path, default=Path("learning_curves.png"))
    args = parser.parse_args(argv)
    labels = args.label if args.label else [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        raise InvalidParameterError(f"{len(labels)} labels for {len(args.runs)} runs")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    fig.suptitle("learning curves (a decision is held for the run's action_hold control steps)",
                 fontsize=9)
    for k, (run, label) in enumerate(zip(args.runs, labels, strict=True)):
        scalars = read_scalars(run)
        colour = f"C{k}"
        for tag, panel in TAGS.items():
            if tag not in scalars:
                continue
            ax = axes[0 if panel == "success" else 1]
            steps, values = scalars[tag]
            evaluation = tag.startswith("eval/")
            ax.plot(steps / 1e6, values, color=colour, ls="-" if evaluation else ":",
                    marker="o" if evaluation else None, ms=3,
                    label=f"{label}: {'evaluation' if evaluation else 'training episodes'}")
    axes[0].set_ylabel("success rate")
    axes[0].set_ylim(-0.03, 1.03)
    axes[1].set_ylabel("return per episode")
    for ax in axes:
        ax.set_xlabel("decisions [millions]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
