import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest
from hypothesis import settings

# Property tests draw the same examples on every run, so CI cannot fail by the luck of the draw;
# HYPOTHESIS_PROFILE=explore draws fresh ones when hunting for bugs.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None, max_examples=200)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r  # noqa: E402

ROBOTS = {
    "planar": planar_2p3r,
    "planar_task_rows": lambda: planar_2p3r(manipulability_rows="task"),
    "ur10e": mobile_ur10e,
    "ur10e_yaw": lambda: mobile_ur10e(yaw=True),
    "ur10e_translational": lambda: mobile_ur10e(manipulability_rows="translational"),
}


@pytest.fixture(params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]()


def random_q(robot, rng, size=None):
    """Configurations inside the limits, arm angles in [-pi, pi]."""
    lo = np.maximum(robot.q_lower, -np.pi)
    hi = np.minimum(robot.q_upper, np.pi)
    shape = (robot.n,) if size is None else (*np.atleast_1d(size), robot.n)
    return rng.uniform(lo, hi, size=shape)
