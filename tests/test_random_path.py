import gymnasium as gym
import numpy as np
import pytest

import mm_phri_env  # noqa: F401
from mm_phri_env.envs import episode_info
from mm_phri_env.exceptions import InvalidParameterError, UnknownNameError
from mm_phri_env.tasks import RandomPathTask, TaskMix, make_task

ROBOTS = [("mm_phri_env/PlanarMM-v0", 2), ("mm_phri_env/MobileUR10e-v0", 3)]


def _corners(pose: np.ndarray, dim: int) -> np.ndarray:
    """The path's distinct waypoints (where it rests between segments)."""
    p = pose[:, :dim]
    keep = np.r_[True, np.any(np.abs(np.diff(p, axis=0)) > 1e-12, axis=1)]
    moving = p[keep]
    d = np.diff(moving, axis=0)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    turn = np.flatnonzero(np.einsum("ij,ij->i", u[1:], u[:-1]) < 1 - 1e-9) + 1
    return np.vstack([moving[0], moving[turn], moving[-1]])


@pytest.mark.parametrize(("env_id", "dim"), ROBOTS)
def test_random_paths_have_the_documented_segments_and_turns(env_id, dim):
    env = gym.make(env_id, task="random-path")
    counts = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        info = episode_info(env, info)
        points = _corners(np.asarray(info["reference"]["pose"]), dim)
        seg = np.diff(points, axis=0)
        counts.add(len(seg))
        assert 2 <= len(seg) <= 5
        length = np.linalg.norm(seg[:, :2], axis=1)  # horizontal length (spatial: z changes too)
        lo, hi = (0.5, 2.5) if dim == 2 else (0.3, 1.0)
        assert np.all(length >= lo - 1e-9) and np.all(length <= hi + 1e-9)
        h = seg[:, :2] / length[:, None]
        turn = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", h[1:], h[:-1]), -1, 1)))
        assert np.all(turn >= 45 - 1e-6) and np.all(turn <= 150 + 1e-6)
        if dim == 3:
            assert np.all((points[1:, 2] >= 0.8) & (points[1:, 2] <= 1.5))
    assert len(counts) >= 3  # the number of segments varies
    # the same seed, the same path
    a = episode_info(env, env.reset(seed=5)[1])["reference"]["pose"]
    np.testing.assert_array_equal(a, episode_info(env, env.reset(seed=5)[1])["reference"]["pose"])


@pytest.mark.parametrize(("env_id", "members"), [
    ("mm_phri_env/PlanarMM-v0", {"random-reach", "random-path"}),
    ("mm_phri_env/MobileUR10e-v0", {"random-reach-3d", "random-path"})])
def test_a_mix_draws_each_member_with_its_own_tolerances(env_id, members):
    env = gym.make(env_id, task="mix")  # the default members follow the robot's layout
    drawn = set()
    for seed in range(10):
        env.reset(seed=seed)
        task = env.unwrapped.task
        drawn.add(task.current.name)
        assert task.lost_distance == task.current.lost_distance
    assert drawn == members


def test_bad_random_path_and_mix_arguments():
    with pytest.raises(InvalidParameterError, match="min_segments"):
        RandomPathTask(min_segments=1)
    with pytest.raises(InvalidParameterError, match="max_segments"):
        RandomPathTask(min_segments=4, max_segments=3)
    with pytest.raises(UnknownNameError, match="random-rech"):
        TaskMix(["random-reach", "random-rech"])
    with pytest.raises(InvalidParameterError, match="share no pose layout"):
        TaskMix(["random-reach", "random-reach-3d"])
    with pytest.raises(InvalidParameterError, match="at least one"):
        make_task("mix", tasks=[])
