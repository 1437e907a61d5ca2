import importlib

import pytest

from mm_phri_env.envs import episode_info

MODULES = ["mm_phri_env", "mm_phri_env.kinematics", "mm_phri_env.redundancy",
           "mm_phri_env.control", "mm_phri_env.tasks", "mm_phri_env.sim", "mm_phri_env.envs",
           "mm_phri_env.paper", "mm_phri_env.study", "agents"]


@pytest.mark.parametrize("module", MODULES)
def test_every_all_name_exists(module):
    mod = importlib.import_module(module)
    assert mod.__all__
    for name in mod.__all__:
        assert getattr(mod, name) is not None, f"{module}.{name}"


def test_exceptions_share_one_base():
    from mm_phri_env import exceptions as E

    for cls in (E.InvalidParameterError, E.InvalidShapeError, E.NonFiniteInputError,
                E.UnknownNameError):
        assert issubclass(cls, E.MMPhriError)


def test_public_api_of_the_design_sketch():
    import gymnasium as gym

    import mm_phri_env
    from mm_phri_env.kinematics import planar_2p3r
    from mm_phri_env.redundancy import make_resolver

    env = gym.make("mm_phri_env/PlanarMM-v0", resolver="pg-exp1", task="paper-rectangle")
    # no TimeLimit wrapper: the env truncates at its task's own limit
    assert env.spec.max_episode_steps is None
    _, info = env.reset(seed=0)
    info = episode_info(env, info)
    assert info["time_limit"] == pytest.approx(env.unwrapped.time_limit) and info["time_limit"] > 100
    assert isinstance(mm_phri_env.__version__, str)
    robot = planar_2p3r()
    assert (robot.n, robot.n_platform, robot.n_arm) == (5, 2, 3)
    sol = make_resolver("mpp", robot).solve([0, 0, 0.3, -2.0, 1.7], [0.1, 0, 0])
    assert sol.qdot.shape == (5,)


@pytest.mark.parametrize("name", ["PlanarMMEnv", "MobileUR10eEnv"])
def test_each_robot_envs_keyword_arguments_are_the_base_envs_with_its_documented_defaults(name):
    import inspect

    import numpy as np

    from mm_phri_env import envs
    from mm_phri_env.envs.base import PLANT_KWARGS, MMPhriEnv

    cls = getattr(envs, name)
    params = inspect.signature(cls).parameters
    shared = [p for p in inspect.signature(MMPhriEnv.__init__).parameters
              if p not in ("self", "robot", "plant")]
    assert list(params) == [*shared, *PLANT_KWARGS]  # written once, in MMPhriEnv
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values())
    # (the docstring tables are held to these defaults in test_env_planar and test_env_mobile_ur10e)
    env = cls(sensor_noise=0.5, control_dt=0.02)
    assert env.control_dt == 0.02 and np.all(env.sensor.noise_std == 0.5)
    # Python's own words for it (torchrl reads them to drop its frameskip), then the valid names
    with pytest.raises(TypeError, match=r"got an unexpected keyword argument 'resolvr'; valid: "
                                        r"resolver, resolver_kwargs"):
        cls(resolvr="mpp")
