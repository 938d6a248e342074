"""MIMO controllers: one controller driving several loading channels together.

A controller with a ``channels`` attribute — a tuple of channel names — is a
MIMO controller. Every loop step the lab calls::

    commands = controller.step(t, targets, measured)

with ``targets`` and ``measured`` float arrays of shape ``(len(channels),)`` in
the order of ``channels`` (SI units of the channels, m or N; ``measured`` is
from the end of the previous step), and expects an array of the same shape
back. ``reset(plant)``, if present, is called once before the run with a
:class:`MimoPlantModel`: the loop step, the identified model of those channels
as a python-control ``StateSpace`` whose inputs are named ``CH_command`` and
outputs ``CH_measured``, each channel's equivalent delay and, where the lab
measured it, the frequency response the model was fitted to.

This is the one door into a multi-actuator lab: vlab's own MIMO controllers
(:mod:`vlab.controllers.mimo_model_based`) come in through it too. A
python-control ``StateSpace`` with several outputs is accepted as a MIMO
controller (:class:`LinearMimoController`), and a one-channel MIMO controller
drives any lab's channel (:class:`MimoOnOneChannel`). A user's MIMO controller
runs behind :class:`GuardedMimoController`: an exception, a wrong shape, a
non-finite command or a step that overruns the loop's budget stops the test
with a reason that names the controller, the channel(s) and the time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional

import control as ct
import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.user import StepBudget
from vlab.errors import InputError


def is_mimo(obj) -> bool:
    """True when ``obj`` declares the channels it drives (the MIMO protocol)."""
    ch = getattr(obj, "channels", None)
    return isinstance(ch, tuple) and len(ch) > 0 and all(isinstance(c, str) for c in ch)


@dataclass
class MimoPlantModel:
    """What a MIMO controller may know about the channels it drives.

    Attributes
    ----------
    dt : float
        Loop step, s.
    channels : tuple of str
        The channels, in the order of the controller's arrays.
    ss : control.StateSpace or None
        Continuous model from the channels' commands (inputs ``CH_command``) to
        their measurements (outputs ``CH_measured``), inner loops closed,
        coupling through the specimen included (identified on the set-up).
    delay_s : ndarray, shape (n,)
        Equivalent delay of each channel, s.
    frf : tuple or None
        ``(freq_hz, h, coherence)``: the measured command → measurement
        frequency response ``h`` (shape ``(nf, n, n)``, from the sampled
        sequences) the model was fitted to, and each output's coherence.
    """

    dt: float
    channels: tuple
    ss: object = None
    delay_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    frf: Optional[tuple] = field(default=None, repr=False)


def named_state_space(a, b, c, d, channels) -> ct.StateSpace:
    """A continuous python-control model with inputs ``CH_command`` and outputs ``CH_measured``.

    Parameters
    ----------
    a, b, c, d : array_like
        State-space matrices.
    channels : sequence of str
        Channel names (one input and one output each).
    """
    return ct.ss(a, b, c, d, inputs=[f"{ch}_command" for ch in channels],
                 outputs=[f"{ch}_measured" for ch in channels])


class LinearMimoController:
    """A python-control MIMO model used as a controller, stepped by hand.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        ``n`` outputs (the commands) and ``n`` inputs (the targets) or ``2n``
        inputs (the targets, then the measurements); continuous (discretised
        by Tustin at the loop step) or discrete at the loop step.
    channels : tuple of str
        The ``n`` channels, in the model's order.
    """

    name = "linear-mimo"

    def __init__(self, system, channels: tuple):
        sys = ct.ss(system)
        n = len(channels)
        if sys.noutputs != n or sys.ninputs not in (n, 2 * n):
            raise InputError(f"a python-control MIMO controller for channels {', '.join(channels)} "
                             f"must have {n} outputs and {n} or {2 * n} inputs (targets[, measured]); "
                             f"found {sys.ninputs} inputs, {sys.noutputs} outputs")
        self.system = system
        self.channels = tuple(channels)
        self._ss = sys

    def reset(self, plant: MimoPlantModel) -> None:
        """Discretise at the loop step and zero the state."""
        sys = self._ss
        if sys.isctime():
            sys = ct.c2d(sys, plant.dt, method="tustin")
        elif sys.dt not in (True, None) and abs(sys.dt - plant.dt) > 1e-12:
            raise InputError(f"discrete controller has dt={sys.dt} s but the loop step is "
                             f"{plant.dt} s")
        self._a, self._b = np.asarray(sys.A, float), np.asarray(sys.B, float)
        self._c, self._d = np.asarray(sys.C, float), np.asarray(sys.D, float)
        n = len(self.channels)
        self._x = np.zeros(self._a.shape[0])
        self._u = np.zeros(self._b.shape[1])
        self._y = np.zeros(n)
        self._tmp = np.zeros_like(self._x)

    def step(self, t: float, targets: np.ndarray, measured: np.ndarray) -> np.ndarray:
        """``y = C x + D u``, ``x ← A x + B u`` with ``u = [targets(, measured)]``."""
        n = len(self.channels)
        u = self._u
        u[:n] = targets
        if u.size > n:
            u[n:] = measured
        np.dot(self._c, self._x, out=self._y)
        self._y += self._d @ u
        np.dot(self._a, self._x, out=self._tmp)
        self._tmp += self._b @ u
        self._x, self._tmp = self._tmp, self._x
        return self._y


class GuardedMimoController(StepBudget):
    """Runs a user's MIMO controller and reports its faults clearly.

    Parameters
    ----------
    inner : object
        The user's controller (``channels``, ``step(t, targets, measured)``,
        optional ``reset(plant)``).
    overrun_steps : int
        Consecutive steps over the real-time budget (the loop step) that stop the test.
    """

    def __init__(self, inner, overrun_steps: int = 5):
        from vlab.controllers.user import controller_name
        self.inner = inner
        self.channels = tuple(inner.channels)
        self.label = controller_name(inner)
        self.name = self.label
        self.overrun_steps = overrun_steps
        self.max_step_s = 0.0
        self.budget_s = math.inf
        self._over = 0
        n = len(self.channels)
        self._targets, self._measured, self._out = np.zeros(n), np.zeros(n), np.zeros(n)

    def _where(self) -> str:
        return (f"controller {self.label!r} on channels {', '.join(self.channels)}"
                if len(self.channels) > 1 else
                f"controller {self.label!r} on channel '{self.channels[0]}'")

    def _fail(self, t: float, what: str):
        from vlab.controllers.user import ControllerError
        return ControllerError(f"{self._where()} {what} at t={t:.3f} s")

    def reset(self, plant: MimoPlantModel) -> None:
        """Reset the user's controller (if it has ``reset``) and the overrun counter."""
        self.budget_s = plant.dt
        self._over = 0
        if hasattr(self.inner, "reset"):
            try:
                self.inner.reset(plant)
            except Exception as exc:  # noqa: BLE001 - reported to the user, named
                from vlab.controllers.user import ControllerError
                raise ControllerError(f"{self._where()} raised {type(exc).__name__} in "
                                      f"reset(): {exc}") from exc

    def step(self, t: float, targets: np.ndarray, measured: np.ndarray) -> np.ndarray:
        """Call the user's ``step`` on copies of the arrays and check its answer and its cost."""
        self._targets[:] = targets
        self._measured[:] = measured
        t0 = time.perf_counter()
        try:
            y = self.inner.step(t, self._targets, self._measured)
        except Exception as exc:  # noqa: BLE001 - reported to the user, named
            raise self._fail(t, f"raised {type(exc).__name__}: {exc}") from exc
        cost = time.perf_counter() - t0
        self._charge(t, cost)
        try:
            arr = np.asarray(y, dtype=float)
        except (TypeError, ValueError):
            raise self._fail(t, f"returned {type(y).__name__}; expected an array of shape "
                                f"({len(self.channels)},)") from None
        if arr.shape != self._out.shape:
            raise self._fail(t, f"returned shape {arr.shape}; expected shape {self._out.shape} "
                                f"(one command per channel: {', '.join(self.channels)})")
        if not np.all(np.isfinite(arr)):
            raise self._fail(t, f"returned {arr.tolist()} (targets {self._targets.tolist()}, "
                                f"measured {self._measured.tolist()})")
        self._out[:] = arr
        return self._out


class MimoOnOneChannel(Compensator):
    """A one-channel MIMO controller on a lab's single channel (the SISO protocol outside).

    Parameters
    ----------
    inner : GuardedMimoController or object
        A MIMO controller with one channel.
    """

    def __init__(self, inner):
        self.inner = inner
        self.name = getattr(inner, "name", type(inner).__name__)
        self._t = np.zeros(1)
        self._m = np.zeros(1)

    def reset(self, plant: PlantModel) -> None:
        """Hand the channel's model to the controller as a one-channel :class:`MimoPlantModel`."""
        super().reset(plant)
        ch = self.inner.channels
        ss = None
        if plant.tf is not None:
            s = ct.ss(plant.tf)
            ss = named_state_space(s.A, s.B, s.C, s.D, ch)
        if hasattr(self.inner, "reset"):
            self.inner.reset(MimoPlantModel(dt=plant.dt, channels=ch, ss=ss,
                                            delay_s=np.array([plant.delay_s])))

    def step(self, t: float, target: float, measured: float) -> float:
        """The controller's one command."""
        self._t[0] = target
        self._m[0] = measured
        return float(self.inner.step(t, self._t, self._m)[0])


def as_mimo_controller(obj, lab_channels: tuple):
    """The MIMO controller for a lab from a user object, a vlab MIMO controller or a python-control model.

    Parameters
    ----------
    obj : object
        A MIMO controller (``channels``), or a python-control model with
        several outputs (it then drives ``lab_channels`` in that order).
    lab_channels : tuple of str
        The channels the lab lets one controller drive together.

    Returns
    -------
    object
        A controller following the MIMO protocol (guarded unless it is vlab's own).
    """
    if isinstance(obj, (ct.StateSpace, ct.TransferFunction)):
        obj = LinearMimoController(obj, tuple(lab_channels))
    if not is_mimo(obj):
        raise InputError(f"controller {obj!r} has no channels tuple; a MIMO controller declares "
                         f"the channels it drives, e.g. channels = {tuple(lab_channels)!r}")
    unknown = [c for c in obj.channels if c not in lab_channels]
    if unknown or len(set(obj.channels)) != len(obj.channels):
        raise InputError(f"MIMO controller channels {obj.channels!r}: each of the lab's channels "
                         f"{', '.join(lab_channels)} at most once")
    if not callable(getattr(obj, "step", None)):
        raise InputError(f"MIMO controller {obj!r} has no step(t, targets, measured) method")
    if type(obj).__module__.startswith("vlab.controllers"):
        return obj
    return GuardedMimoController(obj)


class BoundController:
    """A MIMO controller class bound to a lab's channels: the factory a preset lists.

    Calling it makes ``cls(channels=channels)``; ``name`` and ``summary`` are the
    class's (``--compensator`` and ``vlab describe``).

    Parameters
    ----------
    cls : type
        A MIMO controller class taking ``channels=``.
    channels : tuple of str
        The lab's channels it drives.
    """

    def __init__(self, cls, channels: tuple):
        self.cls = cls
        self.channels = tuple(channels)
        self.name = cls.name
        self.summary = getattr(cls, "summary", "")

    def __call__(self):
        """A new controller on the bound channels."""
        return self.cls(channels=self.channels)

    def __eq__(self, other) -> bool:
        """The same class on the same channels (two readings of one lab file are equal)."""
        if not isinstance(other, BoundController):
            return NotImplemented
        return (self.cls, self.channels) == (other.cls, other.channels)

    def __hash__(self) -> int:
        return hash((self.cls, self.channels))
