"""User-supplied controllers: the protocol, python-control models, and the guard.

Any object with a method ``step(t, target, measured) -> float`` can stand in
for a preset's compensator on a loading channel. It is given, every loop step,

* ``t`` — the time of the step, s;
* ``target`` — what the computational side asks of the channel at the end of
  the step (m, or N for a force actuator);
* ``measured`` — the channel's latest measurement (end of the previous step),
  same unit;

and returns the command for the channel's inner controller (same unit). An
optional ``reset(plant)`` is called once before the run with a
:class:`~vlab.controllers.base.PlantModel` (loop step ``plant.dt``, the
channel's identified closed-loop model ``plant.tf`` and equivalent delay
``plant.delay_s``). A python-control ``TransferFunction`` or ``StateSpace``
(continuous or discrete) is accepted too and discretised at the loop rate: a
SISO model maps target → command; a model with two inputs maps
``[target, measured]`` → command.

Every user controller runs behind :class:`GuardedController`, which turns an
exception, a non-scalar or non-finite return, or a step that overruns the
loop's real-time budget into a :class:`ControllerError` naming the controller,
the channel and the time; the loop stops the test with that reason.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
import time

import control as ct
import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.linear import DigitalFilter
from vlab.errors import InputError


class ControllerError(RuntimeError):
    """A user controller misbehaved during a run (the message says which, where and when)."""


def controller_name(obj) -> str:
    """A readable name of a controller: its own ``name`` attribute, else its class name."""
    own = getattr(obj, "__dict__", {}).get("name") or type(obj).__dict__.get("name")
    return own if isinstance(own, str) else type(obj).__name__


class LinearController(Compensator):
    """A python-control model used as a compensator, stepped by hand.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        SISO (target → command) or two inputs (``[target, measured]`` → command).
    """

    name = "linear"
    summary = "a python-control model (target[, measured] → command)"

    def __init__(self, system):
        self.system = system
        sys = ct.ss(system)
        if sys.noutputs != 1 or sys.ninputs not in (1, 2):
            raise InputError(f"a python-control controller must have 1 output and 1 or 2 inputs "
                             f"(target[, measured]); found {sys.ninputs} inputs, {sys.noutputs} outputs")
        self._ss = sys

    def reset(self, plant: PlantModel) -> None:
        """Discretise at the loop step (Tustin for continuous models)."""
        super().reset(plant)
        sys = self._ss
        if sys.isctime():
            sys = ct.c2d(sys, plant.dt, method="tustin")
        elif sys.dt not in (True, None) and abs(sys.dt - plant.dt) > 1e-12:
            raise InputError(f"discrete controller has dt={sys.dt} s but the loop step is "
                             f"{plant.dt} s")
        self._filters = [DigitalFilter.from_tf(ct.tf(sys[0, i]), plant.dt, method="tustin")
                         for i in range(sys.ninputs)]

    def step(self, t: float, target: float, measured: float) -> float:
        """``C_t(z)·target (+ C_m(z)·measured)``."""
        y = self._filters[0].step(target)
        if len(self._filters) == 2:
            y += self._filters[1].step(measured)
        return y


class StepBudget:
    """What both guards share: consecutive steps over the loop's real-time budget stop the test.

    The guard sets ``budget_s`` (the loop step, s), ``overrun_steps``, ``_over``,
    ``max_step_s`` and provides ``_fail(t, what)``.
    """

    def _charge(self, t: float, cost: float) -> None:
        """Count one step that took ``cost`` s; raise after ``overrun_steps`` over budget in a row."""
        if cost > self.max_step_s:
            self.max_step_s = cost
        if cost > self.budget_s:
            self._over += 1
            if self._over >= self.overrun_steps:
                raise self._fail(t, f"overran the real-time budget of the loop "
                                    f"({1e3 * self.budget_s:.3f} ms per step) {self._over} steps in "
                                    f"a row (last step took {1e3 * cost:.3f} ms)")
        else:
            self._over = 0


class GuardedController(StepBudget, Compensator):
    """Runs a user controller and reports its faults clearly.

    Parameters
    ----------
    inner : object
        The user's controller (``step(t, target, measured)``, optional ``reset(plant)``).
    channel : str
        The loading channel it drives.
    overrun_steps : int
        Consecutive steps over the real-time budget (the loop step) that stop the test.
    """

    def __init__(self, inner, channel: str, overrun_steps: int = 5):
        self.inner = inner
        self.channel = channel
        self.label = controller_name(inner)
        self.name = self.label
        self.overrun_steps = overrun_steps
        self._over = 0
        self.max_step_s = 0.0

    def reset(self, plant: PlantModel) -> None:
        """Reset the user's controller (if it has ``reset``) and the overrun counter."""
        super().reset(plant)
        self.budget_s = plant.dt
        self._over = 0
        if hasattr(self.inner, "reset"):
            try:
                self.inner.reset(plant)
            except Exception as exc:  # noqa: BLE001 - reported to the user, named
                raise ControllerError(f"controller {self.label!r} on channel '{self.channel}' "
                                      f"raised {type(exc).__name__} in reset(): {exc}") from exc

    def _fail(self, t: float, what: str) -> ControllerError:
        return ControllerError(f"controller {self.label!r} on channel '{self.channel}' {what} "
                               f"at t={t:.3f} s")

    def step(self, t: float, target: float, measured: float) -> float:
        """Call the user's ``step`` and check its answer and its cost."""
        t0 = time.perf_counter()
        try:
            y = self.inner.step(t, target, measured)
        except Exception as exc:  # noqa: BLE001 - reported to the user, named
            raise self._fail(t, f"raised {type(exc).__name__}: {exc}") from exc
        cost = time.perf_counter() - t0
        self._charge(t, cost)
        if not isinstance(y, float):
            if np.ndim(y) != 0 and np.size(y) != 1:
                raise self._fail(t, f"returned shape {np.shape(y)}; expected a float")
            try:
                y = float(np.asarray(y).reshape(()))
            except (TypeError, ValueError):
                raise self._fail(t, f"returned {type(y).__name__}; expected a float") from None
        if not math.isfinite(y):
            raise self._fail(t, f"returned {y} (target {target:.6g}, measured {measured:.6g})")
        return y


def load_controller(spec: str):
    """The controller named by an import path ``MODULE:NAME`` (``--compensator MODULE:NAME``).

    The module is looked up on the Python path, then in the current directory.
    A class is instantiated without arguments; any other object (an instance,
    a python-control model) is used as it is.

    Parameters
    ----------
    spec : str
        ``package.module:Name`` (``Name`` may be dotted: ``module:Outer.Inner``).

    Returns
    -------
    object
    """
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise InputError(f"--compensator {spec!r}: expected MODULE:NAME (a module on the Python "
                         f"path and a class or object in it)")
    try:
        try:
            obj = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            # as `python -m` would: a module in the current directory
            if exc.name != module_name.split(".")[0] or os.getcwd() in sys.path:
                raise
            sys.path.append(os.getcwd())
            obj = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the user's input
        raise InputError(f"--compensator {spec!r}: module {module_name!r} does not import "
                         f"({type(exc).__name__}: {exc})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise InputError(f"--compensator {spec!r}: {module_name!r} has no {attr!r}")
        obj = getattr(obj, part)
    if isinstance(obj, type):
        try:
            obj = obj()
        except Exception as exc:  # noqa: BLE001 - reported to the user, named
            raise InputError(f"--compensator {spec!r}: {attr}() could not be created without "
                             f"arguments ({type(exc).__name__}: {exc})") from None
    return obj


def as_compensator(obj, channel: str, names: dict, mimo_channels: tuple = ()):
    """A compensator for ``channel`` from a name, an import path, a python-control model or a user object.

    Parameters
    ----------
    obj : str, Compensator, control.TransferFunction, control.StateSpace or object
        A name of ``names``, ``MODULE:NAME`` (:func:`load_controller`), a
        python-control model, a SISO controller (``step(t, target, measured)``)
        or a MIMO controller (``channels``, see :mod:`vlab.controllers.mimo`).
    channel : str
        The loading channel, for messages.
    names : dict
        ``{name: factory}`` of the compensators the preset accepts.
    mimo_channels : tuple of str
        The channels the lab lets one MIMO controller drive together (empty:
        the lab drives its channels one at a time).

    Returns
    -------
    object
        A SISO compensator, or for a MIMO controller over ``mimo_channels`` the
        MIMO controller (guarded when it is the user's).
    """
    from vlab.controllers.mimo import MimoOnOneChannel, as_mimo_controller, is_mimo
    if isinstance(obj, str):
        if ":" in obj:
            obj = load_controller(obj)
        elif obj not in names:
            raise InputError(f"unknown compensator {obj!r}; accepted: {', '.join(names)} "
                             f"or MODULE:NAME")
        else:
            return names[obj]()
    if isinstance(obj, (ct.TransferFunction, ct.StateSpace)):
        if obj.noutputs == 1:
            return GuardedController(LinearController(obj), channel)
        if not mimo_channels:
            raise InputError(f"a python-control model with {obj.noutputs} outputs is a MIMO "
                             f"controller, but this lab drives its channels one at a time: a "
                             f"controller here must have 1 output and 1 or 2 inputs "
                             f"(target[, measured])")
        return as_mimo_controller(obj, mimo_channels)
    if is_mimo(obj):
        if mimo_channels and len(obj.channels) > 1:
            if set(obj.channels) != set(mimo_channels):
                raise InputError(f"MIMO controller channels {obj.channels!r}: this lab's MIMO "
                                 f"controller drives all of {', '.join(mimo_channels)}")
            return as_mimo_controller(obj, mimo_channels)
        if obj.channels != (channel,):
            allowed = f"all of {', '.join(mimo_channels)}" if mimo_channels else f"('{channel}',)"
            raise InputError(f"MIMO controller channels {obj.channels!r}: here it may drive "
                             f"{allowed}")
        return MimoOnOneChannel(as_mimo_controller(obj, (channel,)))
    if isinstance(obj, Compensator) and type(obj).__module__.startswith("vlab.controllers"):
        return obj
    if not callable(getattr(obj, "step", None)):
        raise InputError(f"controller {obj!r} for channel '{channel}' has no "
                         f"step(t, target, measured) method")
    return GuardedController(obj, channel)
