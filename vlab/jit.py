"""Compiled numeric kernels: numba, with the plain-Python source as the reference.

The hot loop's per-substep physics (the MR dampers of Lehigh's frame, the
MuJoCo substeps they wrap) is written once, as plain Python functions on
floats and preallocated arrays, and compiled with ``numba.njit`` when numba is
installed. Each compiled function keeps its interpreted original as
``kernel.py_func``; the tests run both and compare them, so the plain-Python
version stays the reference the compiled one is checked against.

``VLAB_JIT=0`` in the environment runs the plain-Python versions (slower; the
same results to rounding). Compiled code is cached on disk next to the module
(numba's ``cache=True``): the first run in a fresh installation compiles for a
few seconds, later ones load in a fraction of a second.

:func:`mj_step` is MuJoCo's own ``mj_step(m, d)`` callable from compiled code
(on the raw ``MjModel``/``MjData`` addresses, :func:`address`); in plain
Python it is the bindings' ``mujoco.mj_step``.
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco
import numpy as np

__all__ = ["ENABLED", "njit", "mj_step", "mj_forward", "mj_step2", "address", "int_view", "matvec"]


def _numba():
    if os.environ.get("VLAB_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
        return None
    try:
        import numba
    except ImportError:         # numba missing: the plain-Python kernels run
        return None
    return numba


_NUMBA = _numba()


def _mujoco_library() -> str | None:
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    found += sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco*.dylib")))
    return found[0] if found else None


def _bind(name: str):
    """MuJoCo's ``name(m, d)`` as an external function of compiled code, or None."""
    lib = _mujoco_library()
    if _NUMBA is None or lib is None:
        return None
    import llvmlite.binding as llvm
    from numba import types
    llvm.load_library_permanently(lib)
    # pointers passed as machine integers (same calling convention on 64-bit ABIs)
    return types.ExternalFunction(name, types.void(types.intp, types.intp))


_MJ_STEP = _bind("mj_step")
_MJ_FORWARD = _bind("mj_forward")
_MJ_STEP2 = _bind("mj_step2")
#: True when the kernels are compiled (numba present, MuJoCo's library found, VLAB_JIT not 0)
ENABLED = _MJ_STEP is not None


def address(obj):
    """What a kernel takes for an ``MjModel`` or ``MjData``: its C address when compiled.

    Plain Python (kernels not compiled) gets the object itself, for
    ``mujoco.mj_step``.

    Parameters
    ----------
    obj : mujoco.MjModel or mujoco.MjData
        Kept alive by the caller for as long as the address is used.
    """
    return int(obj._address) if ENABLED else obj


#: ``mj_step(m, d)`` on :func:`address` values: MuJoCo's C function in compiled kernels
mj_step = _MJ_STEP if ENABLED else mujoco.mj_step
#: ``mj_forward(m, d)`` on :func:`address` values, likewise
mj_forward = _MJ_FORWARD if ENABLED else mujoco.mj_forward
#: ``mj_step2(m, d)`` (actuation, acceleration, integration) on :func:`address` values, likewise
mj_step2 = _MJ_STEP2 if ENABLED else mujoco.mj_step2


def int_view(address: int, count: int) -> np.ndarray:
    """``count`` C ints at ``address`` as a NumPy array (no copy; the owner must outlive it).

    Parameters
    ----------
    address : int
        Memory address, e.g. inside an ``MjData``.
    count : int
    """
    return np.ctypeslib.as_array((ctypes.c_int * count).from_address(address))


def njit(fn):
    """Compile ``fn`` with numba (cached, no fast-math) when enabled; else return it unchanged.

    The result has ``py_func``: the interpreted original either way.

    Parameters
    ----------
    fn : callable
        A function on floats, ints and NumPy arrays that numba's nopython mode accepts.
    """
    if not ENABLED:
        fn.py_func = fn
        return fn
    return _NUMBA.njit(cache=True, nogil=True)(fn)


@njit
def matvec(a, x, out) -> None:
    """``out = a @ x`` for small dense matrices, summed in index order (a kernel helper).

    Parameters
    ----------
    a : ndarray, shape (m, n)
    x : ndarray, shape (n,)
    out : ndarray, shape (m,)
        Filled.
    """
    for i in range(a.shape[0]):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        out[i] = acc
