"""Guide the robot from a browser: free guiding, or a participant's within-subject session.

    python scripts/guide.py                                      # free guiding, planar robot
    python scripts/guide.py --env mm_phri_env/MobileUR10e-v0 --task random-reach-3d
    python scripts/guide.py --session studies/sessions/pilot.toml --participant P01 --out results/pilot

Then open the printed address (``http://127.0.0.1:8765/``) in a browser and drag the orange
handle. With a session, the page walks the participant through the conditions in the
participant's counterbalanced order (practice, measured trials, the NASA-TLX, rests); each trial
is written to the Minari dataset ``mm-phri/<participant>-v0`` in ``--out`` as it ends (its
questionnaire answers beside it), so a closed tab or a stopped server loses at most the trial in
flight. Stop the server with Ctrl+C. A bad session file, participant id or a port in use is one
line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from pathlib import Path

from mm_phri_env.exceptions import MMPhriError


def main(argv: list[str] | None = None) -> None:
    """Parse the options and serve until Ctrl+C."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--session", type=Path, default=None, help="a session TOML file")
    p.add_argument("--participant", default=None, help="the participant's id (e.g. P01; never a name)")
    p.add_argument("--out", type=Path, default=Path("results/guide"), help="where the dataset goes")
    p.add_argument("--env", default="mm_phri_env/PlanarMM-v0", help="free guiding: the env id")
    p.add_argument("--resolver", default="pg-exp1", help="free guiding: the resolver")
    p.add_argument("--task", default="paper-rectangle", help="free guiding: the task")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--speed", type=float, default=1.0,
                   help="control steps per real control period (1: real time)")
    p.add_argument("--debug", action="store_true", help="show the traceback of a refused input")
    args = p.parse_args(argv)
    try:
        _run(args)
    except (MMPhriError, OSError) as err:
        if args.debug:
            raise
        print(f"{p.prog}: error: {' '.join(str(err).split())}", file=sys.stderr)
        raise SystemExit(2) from None


def _run(args: argparse.Namespace) -> None:
    from mm_phri_env.guide.server import GuideServer
    from mm_phri_env.guide.session import Session, SessionError

    session = None
    if args.session is not None:
        session = Session.from_toml(args.session)
        if args.participant is None:
            raise SessionError("a session needs --participant (an id such as P01)")
        session.check_envs()
    server = GuideServer(session, args.participant, args.out,
                         free=(args.env, {"resolver": args.resolver, "task": args.task}),
                         host=args.host, port=args.port, speed=args.speed)

    async def serve() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await server.serve(stop, ready=lambda port: print(
            f"guide: open http://{args.host}:{port}/ in a browser (Ctrl+C stops)", flush=True))

    asyncio.run(serve())
    for record in server.finished:
        print(record)


if __name__ == "__main__":
    main()
