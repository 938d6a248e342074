"""Compensators inside compiled steps: a compiled kernel, or the compensator's own Python ``step``.

A loading system's compiled block (:mod:`vlab.hybrid.loop`, "compiled steps")
calls its channels' compensation once per step. A compensator of the library
that has a kernel (``ats``, ``feedforward-error``, the linear filters, the
model-based MIMO controllers) runs as that kernel, inside the block. Every
other compensator — a built-in one without a kernel, a user's Python
controller (guarded as in the plain loop), a python-control model — is called
from the block through numba's object mode, once per step, with the rest of the
step (partition, loading system, MuJoCo, sensors, record, interlocks,
watchdogs) still compiled. A call from compiled code costs about a microsecond.

The protocol, for a block's author::

    slot = PythonCompensator(compensator).slot     # outside the loop, once
    ...
    x_c = python_step(slot, t, target, measured)   # inside the block, SISO
    if x_c != x_c:                                 # NaN: the compensator raised
        return n, STEP_CONTROLLER

    python_step_arrays(slot, t)                    # MIMO: reads and writes the arrays
                                                   # bound with PythonCompensator(…, arrays)

:func:`take_failure` gives the loop the message of the exception the
compensator raised (a :class:`vlab.controllers.user.ControllerError` names the
controller, the channel and the time, as in the plain loop).
"""

from __future__ import annotations

import itertools
import math
import threading
import warnings
import weakref

from vlab.jit import ENABLED, njit

__all__ = ["PythonCompensator", "python_step", "python_step_arrays", "take_failure"]

#: compensators called from compiled blocks, by slot (a slot lives as long as its owner)
_SLOTS: dict[int, object] = {}
_NEXT = itertools.count()
_FAILED = threading.local()


class PythonCompensator:
    """A compensator registered for calls from compiled code.

    Parameters
    ----------
    compensator : object
        SISO: ``step(t, target, measured) -> command``. With ``arrays``: a
        MIMO controller called as ``step(t, *arrays)`` (it reads and writes the
        arrays in place, the same arrays the compiled block works on).
    arrays : tuple of ndarray, optional
        The arrays a MIMO controller's ``step`` takes after ``t``.
    """

    def __init__(self, compensator, arrays: tuple = ()):
        self.slot = next(_NEXT)
        step = compensator.step
        _SLOTS[self.slot] = (lambda t: step(t, *arrays)) if arrays else step
        weakref.finalize(self, _SLOTS.pop, self.slot, None)


def _call(slot: int, t: float, target: float, measured: float) -> float:
    try:
        return float(_SLOTS[slot](t, target, measured))
    except Exception as exc:  # noqa: BLE001 - the loop reports it as the plain loop would
        _FAILED.exc = exc
        return math.nan


def _call_arrays(slot: int, t: float) -> bool:
    try:
        _SLOTS[slot](t)
        return True
    except Exception as exc:  # noqa: BLE001 - the loop reports it as the plain loop would
        _FAILED.exc = exc
        return False


def take_failure(t: float) -> str:
    """Why a compensator called from a compiled block at ``t`` (s) stopped it (then forgotten).

    The message of the exception it raised, or — it returned NaN — the plain
    loop's message for a non-finite value.
    """
    exc = getattr(_FAILED, "exc", None)
    _FAILED.exc = None
    return str(exc) if exc is not None else f"non-finite value in the loop at t={t:.3f} s"


if ENABLED:
    import numba

    # Object mode holds the GIL; numba warns so when a nogil block calls it: expected here.
    warnings.filterwarnings("ignore", message="Code running in object mode won't allow parallel",
                            category=numba.NumbaWarning)

    @numba.njit(cache=True)
    def python_step(slot: int, t: float, target: float, measured: float) -> float:
        """The command of the compensator in ``slot`` (NaN when it raised; :func:`take_failure`)."""
        with numba.objmode(command="float64"):
            command = _call(slot, t, target, measured)
        return command

    @numba.njit(cache=True)
    def python_step_arrays(slot: int, t: float) -> bool:
        """One step of the MIMO controller in ``slot`` on its bound arrays (False when it raised)."""
        with numba.objmode(ok="boolean"):
            ok = _call_arrays(slot, t)
        return ok
else:                       # plain Python kernels: a direct call
    python_step = njit(_call)
    python_step_arrays = njit(_call_arrays)
