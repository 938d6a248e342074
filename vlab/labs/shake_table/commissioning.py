"""Commissioning a shake-table lab's table: identify it with the specimen on, tune its TVC.

The experiment (:func:`identification_run`) is a lab's: the table under its
PID servo at a low commissioning gain (:data:`IDENTIFICATION_KP_FRACTION` of
``table.kp``; its Δp feedback as set), a flat-spectrum periodic noise
(:data:`IDENTIFICATION_RMS_V` RMS, up to 200 Hz or 0.4/Δt) added to the valve
signal, the force actuator (with ``[[channel]]``) holding near zero force under
a low proportional force gain, every sensor with its noise. The valve signal,
LVDT and table accelerometer give the table's FRF
(:func:`vlab.loading.tvc_tuning.table_frf`), on which
:func:`vlab.loading.tvc_tuning.tune` chooses the gains.

The result is deterministic for given parameters and lab file (the noise is
seeded), so it is cached in the process and on disk (:mod:`vlab.cache`); the
controller's own parameters (``table.control``, ``table.tvc_*``) are not part
of the key.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib

import numpy as np

from vlab import identification
from vlab.cache import cached_design
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo
from vlab.loading.tvc import TVCSettings
from vlab.loading.tvc_tuning import (TUNING_KEYS, TVCTuning, TableFRF, manual_settings, table_frf,
                                     tune)
from vlab.params import ParamSet
from vlab.specimen import Specimen

from .specimen import actuator_specs, build_physical, integrator_name, sensors

__all__ = ["identify_table", "table_control", "identification_run"]

#: one excitation period, s, and the periods averaged after a transient one
IDENTIFICATION_PERIOD_S = 4.096
IDENTIFICATION_PERIODS = 5
#: valve excitation RMS, V
IDENTIFICATION_RMS_V = 0.3
#: the commissioning's table P gain as a fraction of table.kp (a low gain leaves the
#: excitation its low-frequency power)
IDENTIFICATION_KP_FRACTION = 0.3
#: seed of the excitation and of the sensor noise
IDENTIFICATION_SEED = 12345


def identification_run(lab, p: ParamSet) -> TableFRF:
    """The commissioning experiment (module docstring); the table's FRF.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    from .loading import table_servo_settings
    cfg = lab.cfg
    dt, dtp = lab.loop_steps(p)
    period = int(round(IDENTIFICATION_PERIOD_S / dt))
    n = period * (IDENTIFICATION_PERIODS + 1)
    spec = build_physical(cfg, p)
    sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    specs = actuator_specs(cfg, p)
    arr = SensorArray(sensors(cfg, p, False), sp, n, np.random.default_rng(IDENTIFICATION_SEED + 1))
    i_x, i_a, i_dp = arr.index("table.lvdt"), arr.index("table.acc"), arr.index("table.dp_force")
    f_max = min(200.0, 0.4 / dt)
    excitation = np.tile(identification.band_limited_noise(period, dt, f_max, IDENTIFICATION_RMS_V,
                                                           seed=IDENTIFICATION_SEED),
                         IDENTIFICATION_PERIODS + 1)
    servo = TableServo(dataclasses.replace(table_servo_settings(p),
                                           kp=IDENTIFICATION_KP_FRACTION * p["table.kp"],
                                           ki=0.0, kd=0.0, velocity_feedforward=0.0),
                       specs[0], dt)
    ctrl, af = sp.ctrl, sp.actuator_force
    it = sp.actuator_index("table")
    valve = ServoValve(specs[0], dt)
    force = None
    if cfg.channel is not None:
        ch = cfg.channel["actuator"]
        force = (sp.actuator_index(ch), ServoValve(specs[1], dt), arr.index(f"{ch}.load_cell"),
                 0.2 / max(specs[1].force_capacity_n, 1.0))
    u, x, a = np.zeros(n), np.zeros(n), np.zeros(n)
    x_m = dp = f_m = 0.0
    for k in range(n):
        u_d = servo.step(0.0, 0.0, x_m, dp) + excitation[k]
        ctrl[it] = valve.flow_rate(u_d, af[it])
        if force is not None:
            jf, fvalve, _, kf = force
            ctrl[jf] = fvalve.flow_rate(-kf * f_m, af[jf])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1)
        x_m, dp = v[i_x], v[i_dp]
        if force is not None:
            f_m = v[force[2]]
        u[k], x[k], a[k] = u_d, x_m, v[i_a]
    return table_frf(u, x, a, period, dt, f_max)


def _key(lab, p: ParamSet) -> tuple:
    text = hashlib.sha256(lab.path.read_bytes()).hexdigest() if lab.path.exists() else ""
    return (str(lab.path), text) + tuple(sorted((k, v) for k, v in p.values.items()
                                                if not k.startswith(TUNING_KEYS)))


@functools.lru_cache(maxsize=8)
def _identified(lab, key: tuple) -> TableFRF:
    p = ParamSet(lab.PARAMS, dict(key[2:]))
    return cached_design("shake-table-table-frf", key[2:] + (key[:2],),
                         lambda: identification_run(lab, p))


def identify_table(lab, p: ParamSet) -> TableFRF:
    """The table's FRF with the specimen on, identified at commissioning (cached).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    return _identified(lab, _key(lab, p))


def table_control(lab, p: ParamSet) -> tuple[TVCSettings | None, dict]:
    """The table controller's settings and the report's ``table_control`` entry.

    ``table.control = pid``: None and the PID gains; ``tvc`` with
    ``table.tvc_tuning = auto``: tuned on :func:`identify_table`; ``manual``:
    the ``table.tvc_*`` values.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    if p["table.control"] == "pid":
        return None, {"control": "pid",
                      "gains": {"kp_v_m": p["table.kp"], "ki_v_m_s": p["table.ki"],
                                "kd_v_s_m": p["table.kd"],
                                "velocity_feedforward": p["table.velocity_feedforward"],
                                "dp_gain_v_n": p["table.dp_gain"]},
                      "source": "the lab's parameters"}
    spec = actuator_specs(lab.cfg, p)[0]
    if p["table.tvc_tuning"] == "manual":
        s = manual_settings(p, spec)
        return s, {"control": "tvc", "tuning": "manual", "gains": TVCTuning.gains(s),
                   "source": "the lab's table.tvc_* parameters"}
    tuning = _tuned(lab, _key(lab, p), float(p["table.tvc_band_hz"]),
                    float(p["table.tvc_velocity_crossover_hz"]))
    return tuning.settings, {
        "control": "tvc", "tuning": "auto", **tuning.report(),
        "source": f"tuned at commissioning on the table FRF identified with the specimen on "
                  f"(valve noise, {IDENTIFICATION_PERIODS} × {IDENTIFICATION_PERIOD_S} s)"}


@functools.lru_cache(maxsize=8)
def _tuned(lab, key: tuple, band_top: float, crossover_hz: float) -> TVCTuning:
    from vlab.errors import InputError
    try:
        return tune(_identified(lab, key), (0.5, band_top), crossover_hz)
    except ValueError as exc:
        raise InputError(f"table.tvc_tuning = auto: {exc}; set table.control=pid or "
                         f"table.tvc_tuning=manual") from None
