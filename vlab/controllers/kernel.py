"""Compensators inside compiled steps: a compiled kernel, or the compensator's own Python ``step``.

A loading system's compiled block (:mod:`vlab.hybrid.loop`, "compiled steps")
calls its channels' compensation once per step, in one of three ways:

1. a compensator of the library that has a kernel (``ats``,
   ``feedforward-error``, the linear filters, the model-based MIMO controllers)
   runs as that kernel — the block's own code;
2. a user's controller written as a :func:`kernel` (a numba-compiled step on a
   state array, :class:`KernelController`) runs compiled too, called through a
   C function pointer (no Python in the step);
3. every other compensator — a user's plain-Python controller (guarded as in
   the plain loop), a python-control model, a built-in one without a kernel —
   is called from the block through numba's object mode, once per step (about
   a microsecond), the rest of the step staying compiled.

The protocol, for a block's author::

    call = CompiledCompensator(compensator).call      # outside the loop, once
    ...
    x_c = compensate(call, t, target, measured)       # inside the block, SISO (2 or 3)
    if x_c != x_c:                                    # NaN: it raised or answered NaN
        return n, STEP_CONTROLLER

    slot = PythonCompensator(controller, arrays).slot # MIMO, always 3: reads and writes the
    if not python_step_arrays(slot, t): ...           # block's own arrays

:func:`take_failure` gives the loop the reason (a
:class:`vlab.controllers.user.ControllerError` naming the controller, the
channel and the time, as in the plain loop).
"""

from __future__ import annotations

import itertools
import math
import threading
import warnings
import weakref

import numpy as np

from vlab.jit import ENABLED, njit

__all__ = ["kernel", "KernelController", "CompiledCompensator", "NO_CALL", "PythonCompensator",
           "compensate", "python_step", "python_step_arrays", "take_failure"]

#: the signature of a controller kernel: ``command = step(state, t, target, measured)``
KERNEL_SIGNATURE = "float64(float64[::1], float64, float64, float64)"

#: compensators called from compiled blocks, by slot (a slot lives as long as its owner)
_SLOTS: dict[int, object] = {}
_OWNERS: dict[int, object] = {}
_NEXT = itertools.count()
_FAILED = threading.local()


class Kernel:
    """A controller's step compiled for vlab's blocks (made by :func:`kernel`).

    Attributes
    ----------
    py_func : callable
        The user's function.
    cfunc : numba cfunc or None
        Its C-callable form, which compiled blocks call (None without numba).
    """

    def __init__(self, fn):
        self.py_func = fn
        self.__name__ = getattr(fn, "__name__", "kernel")
        self.__doc__ = fn.__doc__
        if ENABLED:
            import numba
            self.cfunc = numba.cfunc(KERNEL_SIGNATURE)(fn)
            self._call = numba.njit(KERNEL_SIGNATURE)(fn)     # the same arithmetic, from Python
        else:
            self.cfunc, self._call = None, fn

    def __call__(self, state: np.ndarray, t: float, target: float, measured: float) -> float:
        return self._call(state, t, target, measured)


def kernel(fn) -> Kernel:
    """Compile a controller's step so that it runs inside vlab's compiled blocks.

    ``fn(state, t, target, measured) -> command``: ``state`` a 1-D float64 array
    (C-contiguous) the function may read and write, the others floats (s and the
    channel's SI unit); numba's nopython subset (``math``, NumPy on arrays, no
    Python objects). Use it as :class:`KernelController`'s ``kernel``.

    Parameters
    ----------
    fn : callable
        ``fn(state, t, target, measured) -> float``.

    >>> @kernel
    ... def gain(state, t, target, measured):
    ...     return state[0] * target
    >>> gain(np.array([2.0]), 0.0, 1.5, 0.0)
    3.0
    """
    return Kernel(fn)


class KernelController:
    """A user's SISO controller whose step is a :func:`kernel` (runs compiled in every block).

    Subclasses set the class attribute ``kernel`` and, in ``reset(plant)``,
    ``self.state`` (a 1-D float64 array: gains, filter states…). The plain loop
    calls :meth:`step`, which runs the same kernel on the same state.
    """

    kernel: Kernel
    state: np.ndarray

    def reset(self, plant) -> None:
        """Prepare for a run (override: set ``self.state``).

        Parameters
        ----------
        plant : vlab.controllers.base.PlantModel
            The loop step and the channel's model and delay.
        """
        self.state = np.zeros(1)

    def step(self, t: float, target: float, measured: float) -> float:
        """The kernel on :attr:`state`.

        Parameters
        ----------
        t : float
            Time at the end of the step, s.
        target, measured : float
            The channel's target and latest measurement (its SI unit).
        """
        return self.kernel(self.state, t, target, measured)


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
        _OWNERS[self.slot] = compensator
        weakref.finalize(self, _forget, self.slot)


def _forget(slot: int) -> None:
    _SLOTS.pop(slot, None)
    _OWNERS.pop(slot, None)


#: the :attr:`CompiledCompensator.call` of no compensator (slot −1: the block does without)
NO_CALL = (None, np.zeros(1), -1)


class CompiledCompensator:
    """How a block calls one SISO compensator: its :func:`kernel`, or its Python ``step``.

    Parameters
    ----------
    compensator : object or None
        The channel's compensator as the plain loop calls it (a user's
        controller inside its :class:`~vlab.controllers.user.GuardedController`);
        None: none to call (the block's own kernel, or the command is the target).

    Attributes
    ----------
    call : tuple
        ``(cfunc or None, state, slot)``, what :func:`compensate` takes
        (:data:`NO_CALL` for None).
    """

    def __init__(self, compensator):
        if compensator is None:
            self.call = NO_CALL
            return
        self.python = PythonCompensator(compensator)
        inner = getattr(compensator, "inner", compensator)
        k = getattr(inner, "kernel", None)
        if isinstance(k, Kernel) and k.cfunc is not None:
            state = getattr(inner, "state", None)
            if not (isinstance(state, np.ndarray) and state.dtype == np.float64
                    and state.ndim == 1 and state.flags.c_contiguous):
                raise _owner_error(compensator, f"state {type(state).__name__}: a kernel "
                                   f"controller's state must be a 1-D float64 array")
            self.call = (k.cfunc, state, self.python.slot)
        else:
            self.call = (None, np.zeros(1), self.python.slot)


def _owner_error(owner, what: str):
    from vlab.controllers.user import ControllerError
    fail = getattr(owner, "_fail", None)
    return fail(0.0, what) if fail is not None else ControllerError(f"compensator {what}")


def _call(slot: int, t: float, target: float, measured: float) -> float:
    # every exception is kept for the loop, a Ctrl-C (KeyboardInterrupt) raised by a signal
    # handler while Python runs here included: object mode does not carry it out of the block
    try:
        return float(_SLOTS[slot](t, target, measured))
    except BaseException as exc:  # noqa: BLE001 - the loop reports or re-raises it
        _FAILED.exc = exc
        return math.nan


def _call_arrays(slot: int, t: float) -> bool:
    try:
        _SLOTS[slot](t)
        return True
    except BaseException as exc:  # noqa: BLE001 - the loop reports or re-raises it
        _FAILED.exc = exc
        return False


def _non_finite(slot: int, t: float, target: float, measured: float, command: float) -> None:
    """A kernel answered ``command`` (not finite): the reason its guard would give."""
    from vlab.controllers.user import ControllerError
    owner = _OWNERS.get(slot)
    what = f"returned {command} (target {target:.6g}, measured {measured:.6g})"
    fail = getattr(owner, "_fail", None)
    _FAILED.exc = fail(t, what) if fail is not None else ControllerError(f"compensator {what} "
                                                                         f"at t={t:.3f} s")


def take_failure(t: float) -> str:
    """Why a compensator called from a compiled block at ``t`` (s) stopped it (then forgotten).

    The message of the exception it raised, or — it returned NaN — the plain
    loop's message for a non-finite value. A KeyboardInterrupt or SystemExit
    (a signal handler's, raised while the compensator ran) is raised again
    here, outside the compiled code, as the plain loop would have raised it.
    """
    exc = getattr(_FAILED, "exc", None)
    _FAILED.exc = None
    if exc is not None and not isinstance(exc, Exception):
        raise exc
    return str(exc) if exc is not None else f"non-finite value in the loop at t={t:.3f} s"


if ENABLED:
    import numba

    # Object mode holds the GIL; numba warns so when a nogil block calls it: expected here.
    warnings.filterwarnings("ignore", message="Code running in object mode won't allow parallel",
                            category=numba.NumbaWarning)
    # a kernel controller is passed to the blocks as a first-class function (numba: "experimental")
    warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                            category=numba.NumbaExperimentalFeatureWarning)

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

    @numba.njit(cache=True)
    def _kernel_step(fn, state, slot: int, t: float, target: float, measured: float) -> float:
        command = fn(state, t, target, measured)
        if not math.isfinite(command):
            with numba.objmode():
                _non_finite(slot, t, target, measured, command)
            return math.nan
        return command
else:                       # plain Python kernels: a direct call
    python_step = njit(_call)
    python_step_arrays = njit(_call_arrays)
    _kernel_step = None


@njit
def compensate(call, t: float, target: float, measured: float) -> float:
    """The command of a :class:`CompiledCompensator` (NaN: it failed, :func:`take_failure`).

    Parameters
    ----------
    call : tuple
        :attr:`CompiledCompensator.call`.
    t : float
        Time at the end of the step, s.
    target, measured : float
        The channel's target and latest measurement.
    """
    return _dispatch(call[0], call[1], call[2], t, target, measured)


@njit
def _dispatch(fn, state, slot: int, t: float, target: float, measured: float) -> float:
    if fn is None:          # an argument typed None: numba compiles this branch alone
        return python_step(slot, t, target, measured)
    return _kernel_step(fn, state, slot, t, target, measured)
