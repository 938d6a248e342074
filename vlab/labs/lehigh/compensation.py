"""The actuators' compensators.

One per channel or one MIMO controller, and the plant they are given.
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.controllers.mimo import MimoPlantModel, is_mimo, named_state_space
from vlab.controllers.mimo_model_based import MimoModelBased
from vlab.errors import InputError
from vlab.params import ParamSet

from .parameters import ACTUATORS


class _ControllerSet:
    """The actuator controller of a run: one MIMO controller, or one SISO compensator per channel.

    A MIMO controller (the public protocol of :mod:`vlab.controllers.mimo`, vlab's
    own model-based controllers included) gets the targets and measurements in
    the order of its ``channels``; its commands are put back in actuator order.
    """

    def __init__(self, mimo=None, siso=None):
        self.mimo = mimo
        self.siso = siso
        if mimo is not None:
            order = [ACTUATORS.index(c) for c in mimo.channels]
            self._order = np.array(order) if order != list(range(len(ACTUATORS))) else None
            self._t = np.zeros(len(order))
            self._m = np.zeros(len(order))

    def step(self, t: float, targets: np.ndarray, measured: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Commands of the three actuators, m."""
        if self.mimo is not None:
            if self._order is None:
                out[:] = self.mimo.step(t, targets, measured)
            else:
                np.take(targets, self._order, out=self._t)
                np.take(measured, self._order, out=self._m)
                out[self._order] = self.mimo.step(t, self._t, self._m)
            return out
        for i, c in enumerate(self.siso):
            out[i] = c.step(t, targets[i], measured[i])
        return out

    def describe(self) -> dict:
        """What the report says about the actuator control."""
        m = self.mimo
        if isinstance(m, MimoModelBased):
            return {"name": m.name, "coupled": bool(m.coupled), "model_order": m.model.order,
                    "fit_error_pct": round(m.fit_error_pct, 2),
                    "model_poles_hz": sorted({round(abs(z) / (2 * math.pi), 2) for z in m.model.poles()})}
        if m is not None:
            return {"name": m.name, "coupled": True, "channels": list(m.channels)}
        return {"name": getattr(self.siso[0], "name", type(self.siso[0]).__name__), "coupled": False}


def _channel_delays(f, h, coh, dt, fmax) -> list:
    """Each actuator's diagonal response (hold and indexing removed) and equivalent delay, s."""
    from vlab.identification import FrequencyResponse, equivalent_delay
    out = []
    for i in range(len(ACTUATORS)):
        frf = FrequencyResponse(f, h[:, i, i] * np.exp(-1j * np.pi * f * dt), coh[:, i])
        out.append((frf, max(equivalent_delay(frf, 0.5, min(10.0, fmax)), 0.0)))
    return out


def mimo_plant(p: ParamSet, f, h, coh, dt) -> MimoPlantModel:
    """The identified model of the three actuators that a MIMO controller's ``reset`` receives.

    ``ss``: the matrix all-pole model (order ``tracking.ff_order``, fitted over
    0.5 Hz – ``tracking.fit_hz`` with the coupling) of the measured command →
    LVDT response, as a python-control model named after the actuators.
    """
    from vlab.controllers.mimo_model_based import fit_matrix_all_pole
    fmax = min(float(p["tracking.fit_hz"]), 0.4 / dt)
    h_c = np.asarray(h, complex) * np.exp(-1j * np.pi * f * dt)[:, None, None]
    try:
        model = fit_matrix_all_pole(f, h_c, int(p["tracking.ff_order"]), 0.5, fmax, coh, coupled=True)
        a, b, c = model.state_space()
        ss = named_state_space(a, b, c, np.zeros((len(ACTUATORS),) * 2), ACTUATORS)
    except InputError:
        ss = None
    delays = np.array([d for _, d in _channel_delays(f, h, coh, dt, fmax)])
    return MimoPlantModel(dt=dt, channels=ACTUATORS, ss=ss, delay_s=delays, frf=(f, h, coh))


def _configure_compensators(lab, p, compensator, f, h, coh, dt) -> _ControllerSet:
    if is_mimo(compensator):
        if isinstance(compensator, MimoModelBased):     # vlab's own: tuned by tracking.*
            compensator.ff_order = int(p["tracking.ff_order"])
            compensator.fit_hz = float(p["tracking.fit_hz"])
            compensator.feedback = bool(p["tracking.feedback"])
            compensator.q_error = float(p["tracking.q_error"])
            compensator.q_integral = float(p["tracking.q_integral"])
        compensator.reset(mimo_plant(p, f, h, coh, dt))
        return _ControllerSet(mimo=compensator)
    if not hasattr(compensator, "step"):
        raise InputError(f"compensator {compensator!r} has no step() method")
    import copy
    from vlab.identification import fit_transfer_function
    comps = []
    fmax = min(float(p["tracking.fit_hz"]), 0.4 / dt)
    for frf, delay in _channel_delays(f, h, coh, dt, fmax):
        try:
            tf = fit_transfer_function(frf, 0, 3, fmin=0.5, fmax=fmax)
        except InputError:
            tf = None
        c = copy.deepcopy(compensator)
        c.reset(PlantModel(dt=dt, tf=tf, delay_s=delay))
        comps.append(c)
    return _ControllerSet(siso=comps)
