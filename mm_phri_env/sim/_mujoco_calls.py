"""MuJoCo's physics calls made from compiled code: one control step's physics, for one plant or rows.

The step engine's physics stage is four calls into MuJoCo's C library (the second half of a physics
step, the remaining whole steps, the first half of the next, and the end effector's velocity),
and a vector env made them in a Python loop, row by row, each through the Python bindings. Here
the same C functions are declared to numba by name (:class:`numba.types.ExternalFunction`) and the
JIT links them against the very library the bindings load, so :func:`physics_stage` makes the same
calls, in the same order, on the same ``mjModel``/``mjData`` (by address) without the Python
round trips: the results are bit for bit the bindings' (tested), and the kernels are cached like
the others.

MuJoCo reports a fatal error through its error callback, which the Python bindings turn into a
C++ exception; raised inside a compiled kernel it would end the process rather than raise. The
engine's models are the package's own, with no contacts and a fixed stack, for which MuJoCo
raises no error; a warning (a diverging simulation) is stored in ``mjData.warning`` as usual.

:data:`AVAILABLE` is False where the library file cannot be found or loaded (a MuJoCo build laid
out differently): the callers then make the calls through the bindings, as before.
"""

from __future__ import annotations

import glob
import os

import mujoco
from numba import njit, types

_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)


def _load() -> bool:
    """Make MuJoCo's C symbols visible to numba's linker; False where the library is not found."""
    import llvmlite.binding as llvm

    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(here, pattern))):
            try:
                llvm.load_library_permanently(path)
            except RuntimeError:
                continue
            return True
    return False


#: Whether the compiled physics calls can be made here (else the bindings' calls are used).
AVAILABLE = _load()

# pointers pass as integers (intp): mjModel* and mjData* by their ``_address``, mjtNum* by an
# array's ``ctypes.data``
_P = types.intp
_mj_step = types.ExternalFunction("mj_step", types.void(_P, _P))
_mj_step1 = types.ExternalFunction("mj_step1", types.void(_P, _P))
_mj_step2 = types.ExternalFunction("mj_step2", types.void(_P, _P))
_mj_forward = types.ExternalFunction("mj_forward", types.void(_P, _P))
_mju_mat2Quat = types.ExternalFunction("mju_mat2Quat", types.void(_P, _P))
_mj_objectVelocity = types.ExternalFunction(
    "mj_objectVelocity", types.void(_P, _P, types.intc, types.intc, _P, types.intc))


@njit(cache=True)
def physics_stage(model, data, n_substeps, acc_stage, spatial, site, site_xmat, quat,
                  vel6):  # pragma: no cover - compiled
    """One control step's physics of one plant, as ``MujocoPlant.step_unchecked`` and the engine.

    The state's position and velocity stages are current, so the first physics step needs only
    its second half (``mj_step2``); then ``n_substeps − 1`` whole steps; then the first half of the
    next (``mj_step1``, or ``mj_forward`` where a sensor needs the acceleration stage). Then the
    end-effector site's orientation as a quaternion into ``quat`` (``spatial`` only; from the row
    ``site_xmat[site]``) and its world-frame velocity into ``vel6`` (``mj_objectVelocity``).
    ``model`` and ``data`` are the addresses of the plant's ``mjModel`` and ``mjData``.
    """
    _mj_step2(model, data)
    for _ in range(n_substeps - 1):
        _mj_step(model, data)
    if acc_stage:
        _mj_forward(model, data)
    else:
        _mj_step1(model, data)
    if spatial:
        _mju_mat2Quat(quat.ctypes.data, site_xmat[site].ctypes.data)
    _mj_objectVelocity(model, data, _OBJ_SITE, site, vel6.ctypes.data, 0)


__all__ = ["AVAILABLE", "physics_stage"]
