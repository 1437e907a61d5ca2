"""Recorded people beside simulated ones: fit the person model to each recorded trial and compare.

    python scripts/compare_people.py --data results/pilot --dataset mm-phri/P01-v0 --out results/pilot/fit
    python scripts/compare_people.py --data results/pilot --dataset mm-phri/P01-v0 --practice

Each measured trial of the Minari dataset (``--practice``: the practice trials too) is replayed
through its env (the same states, bit for bit) and measured as the study measures a simulated
person; the scripted person's pace, stiffness, reaction delay, motor noise and planned force
are fitted to it by bounded least squares (``mm_phri_env.guide.fit``), and the fitted person is
run on eight seeds of its own. ``--clone FOLDER`` also fits a behaviour clone of the trials
(``mm_phri_env.guide.cloning``) saved as a learned person's run, which
``scripts/evaluate.py --policy clone=FOLDER`` runs in a study. Writes ``report.md`` (per trial:
the fitted parameters, and per measure the recording beside the fitted people's mean and
spread) and ``fits.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mm_phri_env.exceptions import MMPhriError


def main(argv: list[str] | None = None) -> None:
    """Fit every trial, write the report."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, required=True, help="the folder the session was recorded in")
    p.add_argument("--dataset", required=True, help="the Minari dataset id (mm-phri/<participant>-v0)")
    p.add_argument("--out", type=Path, default=None, help="where the report goes (default: DATA/fit)")
    p.add_argument("--practice", action="store_true", help="fit the practice trials too")
    p.add_argument("--evaluations", type=int, default=60,
                   help="simulated episodes each fit may take at most")
    p.add_argument("--clone", type=Path, default=None,
                   help="also clone an operator from the trials (behaviour cloning) into this run "
                        "folder, for a study's --policy NAME=FOLDER")
    p.add_argument("--no-fit", action="store_true", help="only clone (with --clone)")
    args = p.parse_args(argv)
    try:
        _run(args)
    except (MMPhriError, OSError, ValueError) as err:
        print(f"{p.prog}: error: {' '.join(str(err).split())}", file=sys.stderr)
        raise SystemExit(2) from None


def _run(args: argparse.Namespace) -> None:
    from mm_phri_env.guide import fit as F
    from mm_phri_env.guide.recording import episode_metadata, load_session

    ds = load_session(args.data, args.dataset)
    out = args.out or args.data / "fit"
    out.mkdir(parents=True, exist_ok=True)
    chosen = [i for i in range(ds.total_episodes)
              if args.practice or not episode_metadata(ds, i).get("practice")]
    if not chosen:
        raise MMPhriError(f"{args.dataset} has no {'' if args.practice else 'measured '}trials")
    if args.clone is not None:
        from mm_phri_env.guide.cloning import behaviour_clone

        folder = behaviour_clone(ds, chosen, F.env_maker, args.clone)
        print(f"cloned an operator from {len(chosen)} trials into {folder}/ (a study takes it with "
              f"--policy clone={folder})")
        if args.no_fit:
            return
    fits = []
    for i in chosen:
        print(f"fitting episode {i} ({episode_metadata(ds, i).get('condition', '')}) ...", flush=True)
        fits.append(F.fit_recording(ds, i, F.env_maker, max_evaluations=args.evaluations))
    text = F.report(fits)
    (out / "report.md").write_text(text, encoding="utf-8")
    (out / "fits.json").write_text(json.dumps([
        {"episode": f.index, "condition": f.condition, "parameters": f.parameters,
         "recorded": f.recorded, "simulated": f.simulated, "cost": f.cost,
         "evaluations": f.evaluations, "comparison": F.compare(f)} for f in fits], indent=1),
        encoding="utf-8")
    print(text)
    print(f"wrote report.md and fits.json to {out}/")


if __name__ == "__main__":
    main()
