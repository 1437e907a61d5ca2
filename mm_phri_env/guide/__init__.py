"""A real person in the loop: guide the robot from a browser, run a session, record it.

- :mod:`~mm_phri_env.guide.spring`: the virtual spring-damper from the cursor to the handle.
- :mod:`~mm_phri_env.guide.session`: a session file, its counterbalanced order, the NASA-TLX.
- :mod:`~mm_phri_env.guide.recording`: each trial as an episode of a Minari dataset, and replay.
- :mod:`~mm_phri_env.guide.server`: the page and the real-time control loop (``scripts/guide.py``).

The recording and the server need the ``guide`` extra (``pip install -e ".[guide]"``: Minari with
HDF5, websockets).
"""

from mm_phri_env.guide.session import Session, SessionError, balanced_latin_square, tlx_scores
from mm_phri_env.guide.spring import VirtualSpring

__all__ = ["Session", "SessionError", "VirtualSpring", "balanced_latin_square", "tlx_scores"]
