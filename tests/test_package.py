import importlib

import pytest

MODULES = ["mm_phri_env", "mm_phri_env.kinematics", "mm_phri_env.redundancy",
           "mm_phri_env.control", "mm_phri_env.tasks"]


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
