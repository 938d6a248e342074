"""Commissioning ub-3story.

The table's controller (PID, or TVC tuned on the table FRF identified with the
specimen on), the channels' delays identified on the virtual set-up, the plant
the compensators are given, and the lab's Smith predictor.
"""

from __future__ import annotations

import functools
from typing import Optional

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.controllers.smith import SmithPredictor
from vlab.cache import cached_design
from vlab.loading import table_commissioning
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.tvc import TVCSettings
from vlab.loading.tvc_tuning import TableFRF, tuning_band
from vlab.params import ParamSet
from vlab.specimen import Specimen

from .parameters import PARAMS, actuator_specs, loop_steps
from .specimen import build_physical, sensors
from .loading import (inner_controller, table_closed_loop_tf, table_controller,
                      table_feedforward, table_servo_settings)


def model_delays(p: ParamSet) -> tuple[Optional[float], float]:
    """Equivalent delays (phase slope, 0.5–10 Hz) of the table and actuator loop models, s.

    The table's model is its PID loop's (:func:`.loading.table_closed_loop_tf`):
    None under three-variable control, which has no closed-form model here.
    """
    from vlab.identification import equivalent_delay
    table = (equivalent_delay(table_closed_loop_tf(p), 0.5, 10.0)
             if p["table.control"] == "pid" else None)
    return table, equivalent_delay(inner_controller(p).closed_loop_tf(), 0.5, 10.0)


@functools.lru_cache(maxsize=8)
def _table_frf(items: tuple) -> TableFRF:
    p = ParamSet(PARAMS, dict(items))

    def run() -> TableFRF:
        dt, dtp = loop_steps(p)
        table_spec, act_spec = actuator_specs(p)
        return table_commissioning.identification_run(
            Specimen(build_physical(p), dt, dtp), sensors(p, False), table_spec,
            table_servo_settings(p), dt, ("actuator", act_spec))
    return cached_design("ub-3story-table-frf", items, run)


def identify_table(p: ParamSet) -> TableFRF:
    """The table's FRF (valve V → LVDT, accelerometer) with the specimen on, at commissioning.

    :func:`vlab.loading.table_commissioning.identification_run` on the rig:
    the table under 0.3·kp with periodic valve noise, the actuator holding
    near zero force. Deterministic, cached in the process and on disk.
    """
    return _table_frf(table_commissioning.hardware_key(p))


@functools.lru_cache(maxsize=8)
def _table_control(items: tuple):
    p = ParamSet(PARAMS, dict(items))
    table_spec, _ = actuator_specs(p)
    return table_commissioning.table_control(
        p, table_spec,
        lambda: table_commissioning.tuned(identify_table(p), tuning_band(p),
                                          p["table.tvc_velocity_crossover_hz"]))


def table_control(p: ParamSet) -> tuple[Optional[TVCSettings], dict]:
    """The table controller's settings and the report's ``table_control`` entry.

    ``table.control = pid`` (the default): the lab's PID servo; ``tvc``:
    three-variable control, tuned on :func:`identify_table` (``table.tvc_tuning
    = auto``) or the ``table.tvc_*`` values (``manual``).
    """
    return _table_control(tuple(sorted(p.values.items())))


IDENTIFICATION_S = 8.0


def _identification_run(p: ParamSet, duration_s: float, seed: int = 2024,
                        table_acc: bool = False):
    """Commissioning: band-limited noise on both channels' references, specimen in place.

    The table follows a random displacement reference (0.3–12 Hz, 1 mm RMS)
    and the actuator a random force reference (0.3–12 Hz, 20 N RMS) through
    its inner loop, at the same time and independently; sensors with noise.

    Returns
    -------
    (x_ref, x_meas, f_ref, f_meas, dt) : tuple
        With ``table_acc=True`` also the table accelerometer's history (m/s²) last.
    """
    from scipy import signal
    dt, dtp = loop_steps(p)
    n = int(round(duration_s / dt))
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, [0.3, 12.0], btype="bandpass", fs=1.0 / dt, output="sos")
    r = signal.sosfiltfilt(sos, rng.standard_normal((n + 1, 2)), axis=0)
    r /= np.std(r, axis=0)
    ramp = np.minimum(1.0, np.arange(n + 1) * dt / 0.5)[:, None]
    r *= ramp * np.array([1e-3, 20.0])
    sp = Specimen(build_physical(p), dt, dtp)
    arr = SensorArray(sensors(p, False), sp, n, rng)
    i = {nm: arr.index(nm) for nm in arr.names}
    table_spec, act_spec = actuator_specs(p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = table_controller(p, table_control(p)[0])
    feed = table_feedforward(p)
    inner = inner_controller(p)
    series = isinstance(inner, SeriesSpringForceControl)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index("actuator")
    v = np.zeros(len(arr.names))
    xm, fm, am = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        u_t = servo.step(r[k + 1, 0], feed(r[k + 1, 0]), v[i["table.lvdt"]], v[i["table.acc"]],
                         v[i["table.dp_force"]])
        if series:
            u_a = inner.step(r[k + 1, 1], v[i["table.lvdt"]] + v[i["storey2.lvdt"]],
                             v[i["actuator.lvdt"]], v[i["floor2.acc"]], v[i["actuator.dp_force"]])
        else:
            u_a = inner.step(r[k + 1, 1], v[i["actuator.load_cell"]], v[i["actuator.velocity"]],
                             v[i["floor2.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        xm[k], fm[k], am[k] = v[i["table.lvdt"]], v[i["actuator.load_cell"]], v[i["table.acc"]]
    if table_acc:
        return r[1:, 0], xm, r[1:, 1], fm, dt, am
    return r[1:, 0], xm, r[1:, 1], fm, dt


@functools.lru_cache(maxsize=16)
def _identified(items: tuple) -> dict:
    from vlab.identification import equivalent_delay, h1_frf
    p = ParamSet(PARAMS, dict(items))
    xr, xm, fr, fm, dt = _identification_run(p, IDENTIFICATION_S)
    nper = int(round(2.048 / dt))
    out = {}
    for name, u, y in (("table", xr, xm), ("actuator", fr, fm)):
        frf = h1_frf(u, y, dt, nperseg=nper, fmax=20.0)
        sel = (frf.freq_hz >= 0.5) & (frf.freq_hz <= 10.0)
        out[name] = {"delay_s": float(equivalent_delay(frf, 0.5, 10.0)),
                     "gain": float(np.mean(np.abs(frf.H[sel])))}
    return out


def identify_channels(p: ParamSet) -> dict:
    """Identified delay (phase slope 0.5–10 Hz, s) and mean gain of each channel (cached).

    From a commissioning run on the virtual set-up (:func:`_identification_run`):
    ``{"table": {"delay_s", "gain"}, "actuator": {"delay_s", "gain"}}``. Only
    the parameters of the hardware and its control matter; the splitting
    coefficients are dropped from the cache key.
    """
    keep = {k: v for k, v in p.values.items() if not k.startswith(("alpha_", "unified.", "cross."))
            and k not in ("structure.top_storeys", "structure.top_model",
                          "structure.top_reduced_dofs", "substructure.integrator")}
    if p["specimen.mass_fraction"] == 0.0:
        keep["specimen.mass_fraction"] = 1.0 - p["alpha_m"]
    return _identified(tuple(sorted(keep.items())))


def channel_delays(p: ParamSet) -> tuple[float, float]:
    """Identified delays of the table and the actuator, s (≥ 0)."""
    ident = identify_channels(p)
    return max(0.0, ident["table"]["delay_s"]), max(0.0, ident["actuator"]["delay_s"])


def actuator_plant(p: ParamSet) -> PlantModel:
    """What the actuator channel's compensator is given: its loop model and identified delay."""
    dt, _ = loop_steps(p)
    _, tau_a = channel_delays(p)
    return PlantModel(dt=dt, tf=inner_controller(p).closed_loop_tf(), delay_s=tau_a)


class UnifiedSmith(SmithPredictor):
    """The Smith predictor with defaults for this lab's actuator loop.

    The loop model's poles are its delay-free part ``G0`` (``split_hz`` above
    them); a model with zeros (the series-spring loop's feed-forward zero
    cancels most of its lag) is replaced by the identified delay alone
    (``G0 = 1/(1 + T s)`` with ``T`` half of it).
    """

    name = "smith"
    summary = ("Smith predictor around the actuator's loop (delay-free model G0 = the loop's "
               "lag, PI at 60 Hz)")

    def __init__(self, bandwidth_hz: float = 60.0, kp=None, ki=None, delay_s=None, lag_s=None,
                 split_hz: float = 200.0) -> None:
        super().__init__(bandwidth_hz, kp, ki, delay_s, lag_s, split_hz)

    def reset(self, plant: PlantModel) -> None:
        """Design from ``plant`` (its tf only when it has no zeros)."""
        tf = plant.tf
        if tf is not None and np.atleast_1d(tf.zeros()).size:
            plant = PlantModel(dt=plant.dt, tf=None, delay_s=plant.delay_s,
                               simulate=plant.simulate)
        super().reset(plant)
