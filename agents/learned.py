"""A learned person: a stable-baselines3 policy acting through the same limb as in training.

A run folder holds ``model.zip`` (SB3's archive), ``config.json`` and ``normalizer.npz`` (the
observation and return statistics of SB3's ``VecNormalize`` as plain arrays). Loading one runs
no pickle of the folder's: the normaliser is read with ``allow_pickle=False``, and the entries
SB3 stores in ``model.zip`` as cloudpickles (the policy class, the spaces, the schedules, the
last rollout's buffers) are replaced by objects built here from ``config.json`` before SB3 would
unpickle them. What SB3 still reads from the archive is JSON and the network weights, through
torch's ``weights_only`` loader (a restricted unpickler that builds tensors only).
"""

from __future__ import annotations

import json
import zipfile
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from agents.human import HumanModel
from agents.limb import LimbState
from mm_phri_env._validation import check_rng
from mm_phri_env.exceptions import InvalidParameterError

#: File names beside a saved model.
CONFIG_NAME = "config.json"
NORMALIZE_NAME = "normalizer.npz"
#: The pickled ``VecNormalize`` of runs made before the normaliser was saved as arrays.
LEGACY_NORMALIZE_NAME = "vecnormalize.pkl"
ALGORITHMS = ("ppo", "sac")


class ObservationNormalizer:
    """The observation half of SB3's ``VecNormalize``, frozen, as plain arrays.

    ``normalize(obs) = clip((obs − mean) / √(var + epsilon), −clip, clip)`` as float32, the
    formula of ``VecNormalize.normalize_obs``.

    Args:
        mean, var: Per-entry running mean and variance of the observation.
        clip: The clip of the normalised observation.
        epsilon: Added to the variance.
    """

    def __init__(self, mean: np.ndarray, var: np.ndarray, clip: float, epsilon: float) -> None:
        self.mean = np.asarray(mean, dtype=np.float64)
        self.var = np.asarray(var, dtype=np.float64)
        self.clip = float(clip)
        self.epsilon = float(epsilon)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """Normalise one observation or a batch (the statistics do not change)."""
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon),
                       -self.clip, self.clip).astype(np.float32)


def save_normalizer(vec_normalize: Any, path: str | PathLike[str]) -> None:
    """Write a ``VecNormalize``'s statistics and settings to ``path`` (.npz, plain arrays)."""
    vn = vec_normalize
    np.savez(Path(path), obs_mean=vn.obs_rms.mean, obs_var=vn.obs_rms.var,
             obs_count=np.float64(vn.obs_rms.count), ret_mean=np.asarray(vn.ret_rms.mean),
             ret_var=np.asarray(vn.ret_rms.var), ret_count=np.float64(vn.ret_rms.count),
             clip_obs=np.float64(vn.clip_obs), clip_reward=np.float64(vn.clip_reward),
             epsilon=np.float64(vn.epsilon), gamma=np.float64(vn.gamma),
             norm_obs=np.bool_(vn.norm_obs), norm_reward=np.bool_(vn.norm_reward))


_NORMALIZER_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count",
                    "clip_obs", "clip_reward", "epsilon", "gamma", "norm_obs", "norm_reward")


def read_normalizer(path: str | PathLike[str]) -> dict[str, np.ndarray]:
    """The arrays of a saved normaliser, checked.

    Raises:
        InvalidParameterError: if the file cannot be read, holds a pickle, or lacks an entry.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.array(data[k]) for k in _NORMALIZER_KEYS}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise InvalidParameterError(
            f"{str(path)!r} is not a normaliser saved by this package (entries "
            f"{', '.join(_NORMALIZER_KEYS)}): {err}") from err
    if not all(np.isfinite(arrays[k]).all() for k in ("obs_mean", "obs_var", "ret_mean", "ret_var")):
        raise InvalidParameterError(f"{str(path)!r} holds non-finite statistics")
    return arrays


def restore_normalizer(vec_normalize: Any, path: str | PathLike[str]) -> None:
    """Put the statistics saved at ``path`` into a ``VecNormalize`` (to go on training)."""
    a = read_normalizer(path)
    vn = vec_normalize
    if a["obs_mean"].shape != vn.obs_rms.mean.shape:
        raise InvalidParameterError(
            f"the normaliser at {str(path)!r} is for observations of shape {a['obs_mean'].shape}, "
            f"the env's are {vn.obs_rms.mean.shape}")
    vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = a["obs_mean"], a["obs_var"], float(a["obs_count"])
    vn.ret_rms.mean, vn.ret_rms.var, vn.ret_rms.count = a["ret_mean"], a["ret_var"], float(a["ret_count"])
    vn.clip_obs, vn.clip_reward = float(a["clip_obs"]), float(a["clip_reward"])
    vn.epsilon = float(a["epsilon"])


def load_normalizer(path: str | PathLike[str]) -> ObservationNormalizer:
    """The frozen observation normaliser saved at ``path``."""
    a = read_normalizer(path)
    return ObservationNormalizer(a["obs_mean"], a["obs_var"], float(a["clip_obs"]), float(a["epsilon"]))


def sees_resolver_state(config: dict[str, Any]) -> bool:
    """Whether a run's person sees the resolver's m and γ (runs that predate the key did)."""
    return bool(config.get("observe_resolver_state", True))


def observation_version_of(config: dict[str, Any]) -> int:
    """The observation version a run's policy was trained on (runs that predate the key: 1).

    Raises:
        InvalidParameterError: if the config names an unknown version.
    """
    from mm_phri_env.envs.base import check_observation_version

    return check_observation_version(config.get("observation_version", 1))


def policy_spaces(config: dict[str, Any]) -> tuple[Any, Any]:
    """The observation and action spaces of the policy a run's config describes (env + limb)."""
    import gymnasium as gym

    import mm_phri_env  # noqa: F401  (registers the environments)
    from agents.limb import HumanLimb

    env = gym.make(config["env_id"], resolver=config["resolver"], task=config["task"],
                   **config.get("env_kwargs", {}))
    limb = HumanLimb(env, HumanModel.from_dict(config["human"]),
                     observe_resolver_state=sees_resolver_state(config),
                     observation_version=observation_version_of(config))
    spaces = (limb.observation_space, limb.action_space)
    env.close()
    return spaces


def load_model(path: str | PathLike[str], config: dict[str, Any], env: Any = None) -> Any:
    """Load an SB3 model without unpickling anything from its archive.

    Every entry SB3 stored as a cloudpickle is replaced by an object built from ``config``
    (spaces, policy class, schedules) or by None (the last rollout's buffers, which a loaded
    model does not need). ``env`` (optional) is the env to go on training in.

    Raises:
        InvalidParameterError: if the file is not a readable SB3 archive of the config's algorithm
            and spaces.
    """
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
    from stable_baselines3.sac.policies import SACPolicy

    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as err:
        raise InvalidParameterError(f"{str(path)!r} is not a saved stable-baselines3 model: {err}") from err
    if not isinstance(data, dict):
        raise InvalidParameterError(f"{str(path)!r} is not a saved stable-baselines3 model")
    algo = config["algorithm"]
    obs_space, act_space = policy_spaces(config)
    lr = float(config.get("learning_rate", 3e-4))
    known: dict[str, Any] = {
        "policy_class": ActorCriticPolicy if algo == "ppo" else SACPolicy,
        "observation_space": obs_space, "action_space": act_space,
        "lr_schedule": lambda _progress: lr, "clip_range": float(config.get("clip_range", 0.2)),
        "train_freq": TrainFreq(1, TrainFrequencyUnit.STEP),
    }
    pickled = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    custom = {k: known.get(k) for k in pickled}
    algorithm: Any = {"ppo": PPO, "sac": SAC}[algo]
    try:
        return algorithm.load(str(path), env=env, device="cpu", custom_objects=custom)
    except (OSError, KeyError, ValueError, RuntimeError, EOFError, zipfile.BadZipFile) as err:
        raise InvalidParameterError(
            f"{str(path)!r} could not be loaded as the run's {algo} model: {err}") from err


class RowwisePolicy:
    """A trained policy's deterministic action in float64, evaluated row by row.

    The weights of the policy's multilayer perceptron (SB3's PPO ``MlpPolicy``: its policy
    network then the action net, the action clipped to the action space; SAC's actor: its
    latent network, the mean, then tanh) are copied out as float64 arrays and applied one row at
    a time (:func:`agents._kernels.dense_rows`). A row's action is then the same bits whether it
    is evaluated alone or among any number of others, which torch's batched float32 inference does
    not give; so a study's learned people run as rows of one vector env and their episodes equal
    one-at-a-time runs and resumes. The action differs from SB3's ``predict`` by the float32
    rounding of the latter (tested to 1e-4).

    Raises:
        InvalidParameterError: on a policy of another shape (a non-MLP extractor or activation).
    """

    def __init__(self, model: Any) -> None:
        import torch

        from agents._kernels import IDENTITY, RELU, TANH

        policy = model.policy
        acts = {torch.nn.Tanh: TANH, torch.nn.ReLU: RELU}
        layers: list[tuple[np.ndarray, np.ndarray, int]] = []

        def add(modules: Any, what: str) -> None:
            for module in modules:
                if isinstance(module, torch.nn.Linear):
                    w = module.weight.detach().cpu().double().numpy().copy()
                    b = (module.bias.detach().cpu().double().numpy().copy() if module.bias is not None
                         else np.zeros(w.shape[0]))
                    layers.append((w, b, IDENTITY))
                elif type(module) in acts and layers and layers[-1][2] == IDENTITY:
                    w, b, _ = layers[-1]
                    layers[-1] = (w, b, acts[type(module)])
                elif not isinstance(module, torch.nn.Flatten | torch.nn.Identity):
                    raise InvalidParameterError(
                        f"the policy's {what} holds a {type(module).__name__}; a row-wise "
                        f"evaluation takes Linear layers with Tanh or ReLU activations")

        from stable_baselines3.common.torch_layers import FlattenExtractor

        if hasattr(policy, "actor"):  # SAC: the mean through tanh
            actor = policy.actor
            extractor = actor.features_extractor
            add(actor.latent_pi, "latent network")
            add([actor.mu], "mean")
            w, b, _ = layers[-1]
            layers[-1] = (w, b, TANH)
            self._squash = True
        else:  # PPO's ActorCriticPolicy: the Gaussian's mean
            extractor = policy.pi_features_extractor
            add(policy.mlp_extractor.policy_net, "policy network")
            add([policy.action_net], "action net")
            self._squash = False
        if not isinstance(extractor, FlattenExtractor):
            raise InvalidParameterError(
                f"the policy's features extractor is a {type(extractor).__name__}; a row-wise "
                f"evaluation takes the flattened observation (FlattenExtractor)")
        self._layers = layers
        space = model.action_space
        self._low = np.asarray(space.low, dtype=np.float64)
        self._high = np.asarray(space.high, dtype=np.float64)
        #: The observation width the policy takes.
        self.input_size = layers[0][0].shape[1]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The actions (N, n) of observations (N, input_size) (normalised as in training)."""
        from agents._kernels import dense_rows

        x = np.ascontiguousarray(obs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.input_size:
            raise InvalidParameterError(
                f"observations must have shape (N, {self.input_size}), got {x.shape}")
        for w, b, act in self._layers:
            out = np.empty((x.shape[0], w.shape[0]))
            dense_rows(x, w, b, act, out)
            x = out
        if self._squash:  # SAC: from tanh's [-1, 1] onto the action space's bounds
            x = self._low + 0.5 * (x + 1.0) * (self._high - self._low)
        return np.clip(x, self._low, self._high)


class PolicyOperator:
    """A trained policy behind the ``Operator`` protocol, acting through a :class:`~agents.limb.LimbState`.

    Build it with :meth:`load`. Each step it forms the observation the policy was trained on
    (delayed env observation, intention, own force), normalises it with the training run's
    statistics when there are any, takes the policy's deterministic action and pushes it through
    the person's motor system.

    Args:
        model: A stable-baselines3 model.
        human: The person's limits the policy was trained with.
        obs_rms: Observation normaliser of the training run (:class:`ObservationNormalizer`), or
            None.
        config: The training configuration, kept for reference.
    """

    def __init__(self, model: Any, human: HumanModel, obs_rms: Any = None,
                 config: dict[str, Any] | None = None) -> None:
        self.policy = model
        self.human = human
        self._normalizer = obs_rms
        self.config = dict(config or {})
        self._limb: LimbState | None = None
        self._last_force = np.zeros(0)
        #: Control steps each decision is held for (the run's ``action_hold``).
        self.action_hold = int(self.config.get("action_hold", 1))
        #: Whether the policy sees the resolver's m and γ.
        self.observe_resolver_state = sees_resolver_state(self.config)
        #: The observation version the policy was trained on (it sees later envs' as that one).
        self.observation_version = observation_version_of(self.config)
        self._steps = 0
        self._action = np.zeros(0)
        self._forward: RowwisePolicy | None = None

    @property
    def forward(self) -> RowwisePolicy:
        """The policy's deterministic action, row by row in float64 (:class:`RowwisePolicy`)."""
        if self._forward is None:
            self._forward = RowwisePolicy(self.policy)
        return self._forward

    def decide(self, seen: np.ndarray) -> np.ndarray:
        """The actions (N, n) for the person's observations ``seen`` (N, ·).

        Normalised, then the policy's; each row's bits are independent of the others'.
        """
        if self._normalizer is not None:
            seen = self._normalizer.normalize(seen)
        return self.forward(seen)

    @classmethod
    def load(cls, path: str | PathLike[str]) -> PolicyOperator:
        """Load ``model.zip`` with the ``config.json`` (and ``normalizer.npz``) saved beside it.

        Args:
            path: The model file, or the run folder holding ``model.zip``.

        Raises:
            InvalidParameterError: if the file or its config is missing, names an unknown
                algorithm, or is corrupt, or the normaliser is a pickle or corrupt.
        """
        p = Path(path)
        if p.is_dir():
            p = p / "model.zip"
        if not p.is_file():
            raise InvalidParameterError(f"no saved model at {str(p)!r}")
        cfg_path = p.parent / CONFIG_NAME
        if not cfg_path.is_file():
            raise InvalidParameterError(f"{str(p)!r} has no {CONFIG_NAME} beside it")
        try:
            config = json.loads(cfg_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as err:
            raise InvalidParameterError(f"{str(cfg_path)!r} is not valid JSON: {err}") from err
        algo = config.get("algorithm") if isinstance(config, dict) else None
        if algo not in ALGORITHMS:
            raise InvalidParameterError(
                f"config names algorithm {algo!r}; valid: {', '.join(ALGORITHMS)}")
        missing = [k for k in ("human", "env_id", "resolver", "task") if k not in config]
        if missing:
            raise InvalidParameterError(
                f"{str(cfg_path)!r} lacks {', '.join(missing)} (the person and env the policy "
                f"was trained with)")
        try:
            HumanModel.from_dict(config["human"])
        except (TypeError, ValueError) as err:
            raise InvalidParameterError(f"{str(cfg_path)!r} has a bad 'human': {err}") from err
        model = load_model(p, config)
        normalizer = None
        norm_path = p.parent / NORMALIZE_NAME
        if norm_path.is_file():
            normalizer = load_normalizer(norm_path)
        elif (p.parent / LEGACY_NORMALIZE_NAME).is_file():
            raise InvalidParameterError(
                f"{str(p.parent)!r} keeps its normaliser as a pickle ({LEGACY_NORMALIZE_NAME}), "
                f"which is not loaded (unpickling runs code from the file); if you trust its "
                f"source, convert it once with agents.learned.convert_legacy_normalizer(folder)")
        return cls(model, HumanModel.from_dict(config["human"]), normalizer, config)

    def reset(self, info: dict[str, Any], rng: np.random.Generator | None = None) -> None:
        """Start the limb for a new episode (``rng`` draws the motor noise)."""
        self._limb = LimbState(self.human, info, check_rng("rng", rng),
                               self.observe_resolver_state, self.observation_version)
        self._steps = 0

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The env action for this step.

        Raises:
            InvalidParameterError: if called before :meth:`reset`.
        """
        if self._limb is None:
            raise InvalidParameterError("call reset(info) before act()")
        seen = self._limb.observe(obs, info)
        if self._steps % self.action_hold == 0:  # a decision; between them the action is held
            self._action = self.decide(seen[None])[0]
        self._steps += 1
        env_action, self._last_force = self._limb.act(self._action)
        return env_action

    @property
    def last_force(self) -> np.ndarray:
        """The force the person pushed with at the last step [N, N·m] (n_task,)."""
        return self._last_force

    @property
    def linear(self) -> np.ndarray:
        """Which task axes are forces (the others are torques), once reset."""
        if self._limb is None:
            raise InvalidParameterError("call reset(info) first")
        return self._limb.linear


class PolicyRows:
    """N learned people of one trained policy, a row each of a native vector env.

    The batched :class:`PolicyOperator`: ``reset(infos, rngs)`` with the vector env's batched
    reset info and one generator per row, ``act(obs, infos)`` every step (a row whose episode has
    ended is stepped on and its action ignored, as :func:`~mm_phri_env.episode_log.iter_episodes`
    does). Row i's episode equals the single operator's on the same seed and generator, bit for
    bit: the limb is :class:`~agents.limb.LimbRows`, of which the single limb is one row, and the
    policy is evaluated row by row (:class:`RowwisePolicy`). Each row runs one episode per reset
    (next-step autoresets are not followed).

    Args:
        operator: The trained person (:meth:`PolicyOperator.load`).
        n: Number of rows.
    """

    def __init__(self, operator: PolicyOperator, n: int) -> None:
        from mm_phri_env.exceptions import check_instance

        check_instance("operator", operator, PolicyOperator, "a PolicyOperator (PolicyOperator.load)")
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidParameterError(f"n must be an integer >= 1, got {n!r}")
        self.operator = operator
        self.n = int(n)
        self._limb: Any = None
        self._k = 0
        self._action = np.zeros(0)

    def reset(self, infos: dict[str, Any], rngs: list[np.random.Generator]) -> None:
        """Start every row on its episode: the vector env's reset info and a generator per row."""
        from agents.limb import LimbRows

        op, n = self.operator, self.n
        if not isinstance(rngs, list | tuple) or len(rngs) != n:
            raise InvalidParameterError(f"rngs must be a list of {n} generators, got {rngs!r:.80}")
        keys = ("reference", "wrench_scale", "control_dt", "observation_version")
        rows = [{k: infos[k][i] for k in keys if k in infos} for i in range(n)]
        n_task = np.asarray(rows[0]["wrench_scale"]).shape[0]
        self._limb = LimbRows(op.human, n, n_task, float(rows[0]["control_dt"]),
                              op.observe_resolver_state, op.observation_version)
        self._limb.reset_rows(np.arange(n), rows, [check_rng("rng", g) for g in rngs])
        self._k = 0
        self._action = np.zeros((n, n_task))

    def act(self, obs: np.ndarray, infos: dict[str, Any]) -> np.ndarray:
        """The env actions (N, n_task) for this step.

        Raises:
            InvalidParameterError: if called before :meth:`reset`.
        """
        if self._limb is None:
            raise InvalidParameterError("call reset(infos, rngs) before act()")
        seen = self._limb.observe(obs, np.asarray(infos["ee_pose"]))
        if self._k % self.operator.action_hold == 0:
            self._action = self.operator.decide(seen)
        self._k += 1
        env_action, _ = self._limb.act(self._action)
        return env_action


def convert_legacy_normalizer(folder: str | PathLike[str]) -> Path:
    """Convert a run's pickled ``vecnormalize.pkl`` to ``normalizer.npz`` (unpickles it: trust it).

    Returns:
        The path written.
    """
    import pickle

    folder = Path(folder)
    with (folder / LEGACY_NORMALIZE_NAME).open("rb") as fh:
        vn = pickle.load(fh)
    out = folder / NORMALIZE_NAME
    save_normalizer(vn, out)
    return out


def evaluate_rows(operator: PolicyOperator, env_id: str, seeds: list[int],
                  max_episode_steps: int | None = None, rows: int = 32,
                  **env_kwargs: Any) -> list[dict[str, Any]]:
    """One episode per seed of a trained person, in batches of ``rows`` on the native vector env.

    Episode i runs sub-env seed ``seeds[i]`` with the limb's noise drawn as :class:`~agents.limb.HumanLimb`
    draws it (from the sub-env's generator), deciding every ``action_hold`` control steps on
    the normalised delayed observation, deterministically: each episode is the one the policy
    has on that seed through ``HumanLimb`` and :class:`PolicyOperator`, bit for bit (the policy is
    evaluated row by row: :class:`RowwisePolicy`), at a fraction of one env's cost per step. A
    row whose episode has ended stands still until its batch is done.

    Returns:
        Per episode: ``seed``, ``success``, ``steps``, ``time_s`` (steps × control period),
        ``path_error_rms_m`` (of ``info["path_error"]``) and ``effort_Ns`` (∫‖F‖dt of the limb's
        force on the linear axes).
    """
    import gymnasium as gym

    from agents.limb import LimbRows

    if not seeds:
        raise InvalidParameterError("evaluate_rows needs at least one seed")
    n = min(len(seeds), int(rows))
    vec: Any = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                            max_episode_steps=max_episode_steps, **env_kwargs).unwrapped
    n_task = vec.single_action_space.shape[0]
    dt = vec.envs[0].control_dt
    limb = LimbRows(operator.human, n, n_task, dt, operator.observe_resolver_state,
                    operator.observation_version)
    hold = operator.action_hold
    results: list[dict[str, Any]] = []
    try:
        for start in range(0, len(seeds), n):
            batch = list(seeds[start: start + n])
            used = len(batch)
            padded = batch + [batch[-1]] * (n - used)  # spare rows stand still from the start
            obs, infos = vec.reset(seed=padded)
            keys = ("reference", "wrench_scale", "control_dt", "observation_version", "target",
                    "ee_pose")
            limb.reset_rows(np.arange(n), [{k: infos[k][i] for k in keys} for i in range(n)],
                            [np.random.default_rng(vec.envs[i].np_random.integers(2**63))
                             for i in range(n)])
            seen = limb.observe(obs, infos["ee_pose"])
            active = np.arange(n) < used
            steps = np.zeros(n, dtype=np.int64)
            err2 = np.zeros(n)
            effort = np.zeros(n)
            success = np.zeros(n, dtype=bool)
            action = np.zeros((n, n_task))
            k = 0
            while active.any():
                if k % hold == 0:
                    action = operator.decide(seen)
                env_action, force = limb.act(action)
                obs, _, terminated, truncated, info = vec.step(env_action, active=active)
                idx = np.flatnonzero(active)
                seen[idx] = limb.observe(obs[idx], info["ee_pose"][idx], rows=idx)
                steps[idx] += 1
                err2[idx] += info["path_error"][idx] ** 2
                effort[idx] += np.sqrt(np.sum(force[idx][:, limb.linear] ** 2, axis=1)) * dt
                ended = (terminated | truncated) & active
                success[ended] = info["is_success"][ended]
                active &= ~ended
                k += 1
            for j, seed in enumerate(batch):
                results.append({"seed": int(seed), "success": bool(success[j]), "steps": int(steps[j]),
                                "time_s": float(steps[j] * dt),
                                "path_error_rms_m": float(np.sqrt(err2[j] / max(steps[j], 1))),
                                "effort_Ns": float(effort[j])})
    finally:
        vec.close()
    return results
