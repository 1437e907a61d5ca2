"""A session recorded as a Minari dataset, an episode at a time, and replayed through the env.

Each trial is one episode of its condition's env. The dataset holds each step's observation, the
action (the normalised wrench the participant's drag applied), reward, termination, truncation
and info (the env's: q, q̇, m, γ, the wrenches, … with ``wall_time`` [s since the epoch], the
step's ``lateness`` [s] and the ``condition`` number added), and per episode its metadata: the
participant id, the condition, whether it was practice, the seed, and the env's keyword
arguments. Each episode is written when it ends (Minari's ``DataCollector.add_to_dataset``), so
a closed tab or a killed server loses at most the episode in flight. The questionnaire's
answers go into ``questionnaire.json`` beside the dataset as each is given, and into the
dataset's metadata.

The env is deterministic given its seed and actions, so :func:`replay` steps a recorded
episode again and compares every observation and the joint state, bit for bit.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mm_phri_env.exceptions import MMPhriError

#: Info keys the recording adds to the env's own.
ADDED_INFO = ("wall_time", "lateness", "condition")


class SessionRecorder:
    """One participant's session as a Minari dataset in ``folder`` (see the module docstring).

    For each trial: :meth:`begin` (its env, condition and metadata), :meth:`reset` with the
    env's first observation and info, :meth:`step` after every env step, :meth:`end_episode`
    when it ends (the episode is written then). Minari's own ``DataCollector`` needs jax for its
    buffers; the recorder fills Minari's ``EpisodeBuffer`` itself and hands it to Minari's storage.

    Args:
        folder: Where the dataset lives (Minari's datasets path for it); created.
        participant: The participant's id.
        session: The session's keys (its ``to_dict()``), kept in the dataset's description.
        dataset_id: Minari's id, ``namespace/name-v0`` (default ``mm-phri/<participant>-v0``).
    """

    def __init__(self, folder: Any, participant: str, session: dict[str, Any],
                 dataset_id: str | None = None) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.participant = participant
        self.session = session
        self.dataset_id = dataset_id or f"mm-phri/{participant}-v0"
        self.dataset: Any = None
        self.answers: dict[str, Any] = {}
        self.episodes = 0
        self._env: Any = None
        self._meta: dict[str, Any] = {}
        self._condition = 0
        self._obs: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []
        self._rewards: list[float] = []
        self._terms: list[bool] = []
        self._truncs: list[bool] = []
        self._infos: dict[str, list[Any]] = {}

    def _env_path(self) -> None:
        os.environ["MINARI_DATASETS_PATH"] = str(self.folder.resolve())

    def begin(self, env: gym.Env, condition: int, meta: dict[str, Any]) -> None:
        """Start a trial on ``env`` (``meta``: its episode metadata, JSON-able values)."""
        self._env = env
        self._condition = int(condition)
        self._meta = {"participant": self.participant, **meta}
        self._obs, self._actions, self._rewards, self._terms, self._truncs = [], [], [], [], []
        self._infos = {}

    def _keep_info(self, info: dict[str, Any], lateness: float) -> None:
        info = {**info, "wall_time": np.float64(time.time()), "lateness": np.float64(lateness),
                "condition": np.int64(self._condition)}
        for key, value in info.items():
            self._infos.setdefault(key, []).append(np.asarray(value))

    def reset(self, obs: np.ndarray, info: dict[str, Any]) -> None:
        """The trial's first observation and info (the env's reset's)."""
        self._obs.append(np.asarray(obs))
        self._keep_info(info, 0.0)

    def step(self, action: np.ndarray, obs: np.ndarray, reward: float, terminated: bool,
             truncated: bool, info: dict[str, Any], lateness: float = 0.0) -> None:
        """One env step of the trial (``lateness``: how late it started [s])."""
        self._actions.append(np.asarray(action))
        self._obs.append(np.asarray(obs))
        self._rewards.append(float(reward))
        self._terms.append(bool(terminated))
        self._truncs.append(bool(truncated))
        self._keep_info(info, lateness)

    def end_episode(self) -> int:
        """Write the trial's episode (a new dataset at the first, appended after); its index.

        Raises:
            MMPhriError: before :meth:`begin`, or for an episode without a step.
        """
        import minari
        from minari.data_collector.episode_buffer import EpisodeBuffer

        if self._env is None or not self._actions:
            raise MMPhriError("end_episode() needs a trial begun and stepped at least once")
        self._env_path()
        if self.dataset is None and self.dataset_id in minari.list_local_datasets():
            self.dataset = minari.load_dataset(self.dataset_id)  # a resumed session
            self.episodes = self.dataset.total_episodes
        buf = EpisodeBuffer(
            id=self.episodes, seed=int(self._meta.get("seed", 0)),
            observations=np.stack(self._obs), actions=np.stack(self._actions),
            rewards=list(self._rewards), terminations=list(self._terms),
            truncations=list(self._truncs),
            infos={k: np.stack(v) for k, v in self._infos.items()})
        meta = {k: (json.dumps(v) if isinstance(v, dict | list) else v)
                for k, v in self._meta.items()}
        if self.dataset is None:
            env = self._env
            with warnings.catch_warnings():  # no author e-mail: a participant's data carry none
                warnings.filterwarnings("ignore", message=".*(author_email|code_permalink).*")
                self.dataset = minari.create_dataset_from_buffers(
                    dataset_id=self.dataset_id, buffer=[buf], env=env.spec, eval_env=env.spec,
                    action_space=env.action_space, observation_space=env.observation_space,
                    algorithm_name="a person (mm-phri-env guide)", author="mm-phri-env guide",
                    description=json.dumps({"participant": self.participant,
                                            "session": self.session}))
        else:
            self.dataset.storage.update_episodes([buf])
        index = self.episodes
        self.dataset.storage.update_episode_metadata([meta], [index])
        self.episodes += 1
        self._env = None
        return index

    def answer(self, condition: str, scores: dict[str, int]) -> None:
        """Keep a questionnaire answer for ``condition`` (written at once, and into the dataset)."""
        self.answers[condition] = scores
        path = self.folder / f"{self.participant}_questionnaire.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.answers, indent=1), encoding="utf-8")
        tmp.replace(path)
        if self.dataset is not None:
            self.dataset.storage.update_metadata({"questionnaire": json.dumps(self.answers)})


def load_session(folder: Any, dataset_id: str) -> Any:
    """The Minari dataset ``dataset_id`` kept in ``folder``."""
    import minari

    os.environ["MINARI_DATASETS_PATH"] = str(Path(folder).resolve())
    if dataset_id not in minari.list_local_datasets():
        raise MMPhriError(f"no dataset {dataset_id!r} in {str(folder)!r}; it holds: "
                          f"{', '.join(sorted(minari.list_local_datasets())) or 'none'}")
    return minari.load_dataset(dataset_id)


def replay(dataset: Any, index: int, make_env: Callable[[dict[str, Any]], gym.Env]) -> dict[str, Any]:
    """Step episode ``index``'s actions through a fresh env; how far its states are from the record.

    ``make_env(metadata)`` builds the episode's env from its metadata (its condition's). Returns
    the largest absolute differences of the observations and of ``q`` and ``q_velocity``
    (zero: the same bits) and the number of steps.
    """
    meta = episode_metadata(dataset, index)
    episode = dataset[index]
    env = make_env(meta)
    obs, info = env.reset(seed=int(meta["seed"]))
    observations = np.asarray(episode.observations)
    worst = {"observations": float(np.max(np.abs(obs - observations[0]))),
             "q": float(np.max(np.abs(info["q"] - np.asarray(episode.infos["q"])[0]))), "q_velocity": 0.0}
    for k, action in enumerate(np.asarray(episode.actions)):
        obs, _, _, _, info = env.step(action)
        worst["observations"] = max(worst["observations"],
                                    float(np.max(np.abs(obs - observations[k + 1]))))
        worst["q"] = max(worst["q"], float(np.max(np.abs(info["q"] - episode.infos["q"][k + 1]))))
        worst["q_velocity"] = max(worst["q_velocity"], float(np.max(np.abs(
            info["q_velocity"] - episode.infos["q_velocity"][k + 1]))))
    env.close()
    worst["steps"] = len(episode.actions)
    return worst


def episode_metadata(dataset: Any, index: int) -> dict[str, Any]:
    """Episode ``index``'s metadata (its trial's), JSON values parsed back."""
    meta = dict(next(iter(dataset.storage.get_episode_metadata([index]))))
    out: dict[str, Any] = {}
    for k, v in meta.items():
        v = v.item() if isinstance(v, np.generic) else v
        if isinstance(v, bytes):
            v = v.decode()
        if isinstance(v, str) and v.startswith(("{", "[")):
            v = json.loads(v)
        out[k] = v
    return out
