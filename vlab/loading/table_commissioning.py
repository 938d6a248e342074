"""Commissioning a shake table with the specimen on: identify its FRF, choose its controller.

The experiment (:func:`identification_run`) is what a table lab does before a
test: the table under its PID servo at a low commissioning gain
(:data:`IDENTIFICATION_KP_FRACTION` of its ``kp``, no I, D or feed-forward;
its Δp feedback as set), a flat-spectrum periodic noise
(:data:`IDENTIFICATION_RMS_V` RMS, up to 200 Hz or 0.4/Δt) added to the valve
signal, a force actuator on the specimen (if the rig has one) holding near
zero force under a low proportional force gain, every sensor with its noise.
The valve signal, LVDT and table accelerometer give the table's FRF
(:func:`vlab.loading.tvc_tuning.table_frf`), on which
:func:`vlab.loading.tvc_tuning.tune` chooses the TVC gains.

:func:`table_control` turns ``table.control`` / ``table.tvc_tuning`` into the
controller's settings and the report's ``table_control`` entry; each lab
caches its own identification (it is deterministic for given parameters).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np

from vlab import identification
from vlab.errors import InputError
from vlab.loading.hydraulics import HydraulicActuatorSpec, ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import TVCSettings
from vlab.loading.tvc_tuning import (TUNING_KEYS, TVCTuning, TableFRF, displacement_loop,
                                     manual_settings, table_frf, tune)
from vlab.params import ParamSet

__all__ = ["identification_run", "table_control", "tuned", "pid_gains", "hardware_key",
           "tvc_plant_model",
           "IDENTIFICATION_PERIOD_S", "IDENTIFICATION_PERIODS"]

#: one excitation period, s, and the periods averaged after a transient one
IDENTIFICATION_PERIOD_S = 4.096
IDENTIFICATION_PERIODS = 5
#: valve excitation RMS, V
IDENTIFICATION_RMS_V = 0.3
#: the commissioning's table P gain as a fraction of the lab's (a low gain leaves the
#: excitation its low-frequency power)
IDENTIFICATION_KP_FRACTION = 0.3
#: seed of the excitation and of the sensor noise
IDENTIFICATION_SEED = 12345
#: the holding force actuator's proportional gain, V per N of force capacity
HOLD_GAIN_V = 0.2


def identification_run(specimen, sensor_list, table_spec: HydraulicActuatorSpec,
                       servo: TableServoSettings, dt: float,
                       hold: Optional[tuple[str, HydraulicActuatorSpec]] = None) -> TableFRF:
    """The commissioning experiment (module docstring); the table's FRF.

    Parameters
    ----------
    specimen : vlab.specimen.Specimen
        The rig with the specimen on, at rest; its table actuator is ``"table"``.
    sensor_list : list of vlab.loading.sensors.Sensor
        Its sensors with their noise (``table.lvdt``, ``table.acc``,
        ``table.dp_force``, and ``<actuator>.load_cell`` with ``hold``); the
        noise is seeded (:data:`IDENTIFICATION_SEED` + 1).
    table_spec : HydraulicActuatorSpec
    servo : TableServoSettings
        The lab's table servo (its ``kp`` scaled, its Δp feedback kept).
    dt : float
        Loop step, s.
    hold : (str, HydraulicActuatorSpec), optional
        A force actuator on the specimen (its name and spec), held near zero force.
    """
    period = int(round(IDENTIFICATION_PERIOD_S / dt))
    n = period * (IDENTIFICATION_PERIODS + 1)
    sensors = SensorArray(sensor_list, specimen, n, np.random.default_rng(IDENTIFICATION_SEED + 1))
    i_x, i_a, i_dp = (sensors.index(c) for c in ("table.lvdt", "table.acc", "table.dp_force"))
    f_max = min(200.0, 0.4 / dt)
    excitation = np.tile(identification.band_limited_noise(period, dt, f_max, IDENTIFICATION_RMS_V,
                                                           seed=IDENTIFICATION_SEED),
                         IDENTIFICATION_PERIODS + 1)
    ctl = TableServo(dataclasses.replace(servo, kp=IDENTIFICATION_KP_FRACTION * servo.kp,
                                         ki=0.0, kd=0.0, velocity_feedforward=0.0),
                     table_spec, dt)
    ctrl, af = specimen.ctrl, specimen.actuator_force
    it = specimen.actuator_index("table")
    valve = ServoValve(table_spec, dt)
    if hold is not None:
        name, spec = hold
        jf, fvalve = specimen.actuator_index(name), ServoValve(spec, dt)
        i_f, kf = sensors.index(f"{name}.load_cell"), HOLD_GAIN_V / max(spec.force_capacity_n, 1.0)
    u, x, a = np.zeros(n), np.zeros(n), np.zeros(n)
    x_m = dp = f_m = 0.0
    for k in range(n):
        u_d = ctl.step(0.0, 0.0, x_m, dp) + excitation[k]
        ctrl[it] = valve.flow_rate(u_d, af[it])
        if hold is not None:
            ctrl[jf] = fvalve.flow_rate(-kf * f_m, af[jf])
        specimen.advance()
        specimen.sense()
        v = sensors.read(k + 1)
        x_m, dp = v[i_x], v[i_dp]
        if hold is not None:
            f_m = v[i_f]
        u[k], x[k], a[k] = u_d, x_m, v[i_a]
    return table_frf(u, x, a, period, dt, f_max)


def hardware_key(p: ParamSet) -> tuple:
    """The sorted parameter items a table identification depends on: all but the controller's
    own (:data:`~vlab.loading.tvc_tuning.TUNING_KEYS`; the experiment runs under fixed
    commissioning gains), for a cache key."""
    return tuple(sorted((k, v) for k, v in p.values.items() if not k.startswith(TUNING_KEYS)))


def tuned(frf: TableFRF, band_hz: tuple[float, float], crossover_hz: float) -> TVCTuning:
    """:func:`vlab.loading.tvc_tuning.tune`, its refusal as a one-line input error."""
    try:
        return tune(frf, band_hz, crossover_hz)
    except ValueError as exc:
        raise InputError(f"table.tvc_tuning = auto: {exc}; set table.control=pid or "
                         f"table.tvc_tuning=manual") from None


def table_control(p: ParamSet, spec: HydraulicActuatorSpec, auto: Callable[[], TVCTuning],
                  manual: Optional[Callable[[], TVCSettings]] = None
                  ) -> tuple[Optional[TVCSettings], dict]:
    """The table controller's settings and the report's ``table_control`` entry.

    ``table.control = pid``: None and the PID gains; ``tvc`` with
    ``table.tvc_tuning = manual``: the ``table.tvc_*`` values; ``auto``: the
    tuning ``auto()`` returns (the lab's cached :func:`tuned` on its
    :func:`identification_run`).

    Parameters
    ----------
    p : ParamSet
    spec : HydraulicActuatorSpec
        The table actuator.
    auto : callable
        The auto tuning, called only with ``table.tvc_tuning = auto``.
    manual : callable, optional
        The manual settings (default :func:`vlab.loading.tvc_tuning.manual_settings`).
    """
    if p["table.control"] == "pid":
        return None, {"control": "pid", "gains": pid_gains(p), "source": "the lab's parameters"}
    if p["table.tvc_tuning"] == "manual":
        s = manual() if manual is not None else manual_settings(p, spec)
        return s, {"control": "tvc", "tuning": "manual", "gains": TVCTuning.gains(s),
                   "source": "the lab's table.tvc_* parameters"}
    tuning = auto()
    return tuning.settings, {
        "control": "tvc", "tuning": "auto", **tuning.report(),
        "source": f"tuned at commissioning on the table FRF identified with the specimen on "
                  f"(valve noise, {IDENTIFICATION_PERIODS} × {IDENTIFICATION_PERIOD_S} s)"}


def pid_gains(p: ParamSet) -> dict:
    """A PID table servo's gains (``table.kp`` …) as a report's ``table_control`` entry states them."""
    return {"kp_v_m": p["table.kp"], "ki_v_m_s": p["table.ki"], "kd_v_s_m": p["table.kd"],
            "velocity_feedforward": p["table.velocity_feedforward"],
            "dp_gain_v_n": p["table.dp_gain"]}


def tvc_plant_model(frf: TableFRF, settings: TVCSettings, dt: float):
    """What a compensator on a TVC table's command path is given: the tuned loop as a delay.

    The displacement loop ``x/x_ref`` predicted on the identified FRF
    (:func:`vlab.loading.tvc_tuning.displacement_loop`) is near 1 with a
    small lag, not a PID loop's first order: a pure delay, its phase slope
    over 0.5–10 Hz (≥ 0).
    """
    from vlab.controllers.base import PlantModel
    loop = displacement_loop(frf, settings)
    return PlantModel(dt=dt, tf=None,
                      delay_s=max(0.0, identification.equivalent_delay(loop, 0.5, 10.0)))
