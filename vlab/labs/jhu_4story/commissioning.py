"""Commissioning jhu-4story.

Identifying ``H_EXP`` on the virtual set-up and designing C_f and C_D; from the
table experiment (the table valve excited, the specimen on), the table's own
FRF, on which its three-variable controller is tuned (:func:`table_control`,
:mod:`vlab.loading.tvc_tuning`).
"""

from __future__ import annotations


import dataclasses
import functools

import numpy as np


from vlab.cache import cached_design
from vlab.errors import InputError
from vlab.controllers.base import PlantModel
from vlab.controllers.force_control import (ForceControlDesign, design_force_control, table_flow_model)
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo
from vlab.loading.tvc_tuning import (TUNING_KEYS, TVCTuning, manual_settings, table_frf, tune,
                                     tuning_band)
from vlab import identification
from vlab.params import ParamSet
from vlab.specimen import Specimen

from .parameters import PARAMS, actuator_specs, loop_steps
from .specimen import build_physical, sensors, table_servo_settings

#: identification: one excitation period, s, and the periods averaged after a transient one
IDENTIFICATION_PERIOD_S = 8.192
IDENTIFICATION_PERIODS = 10
#: the commissioning experiments: (valve excited — 0 table, 1 force —, excitation RMS, V).
#: The force loop is designed on the first and the last; the decoupler on the first two:
#: the force stays near zero in the second, as it does where the decoupler works (at 0.2 V
#: the force valve's square-root law biases Ĥ_fe,uf by several per cent, which C_f
#: tolerates and C_D does not; at 0.01 V the anti-resonance is lost in the load-cell noise)
IDENTIFICATION_EXPERIMENTS = ((0, 0.3), (1, 0.01), (1, 0.2))
#: table P gain during identification, V/m: a low commissioning gain leaves the excitation
#: its low-frequency power (a stiff loop suppresses it and ill-conditions the MIMO estimate)
IDENTIFICATION_TABLE_KP = 300.0
#: parameters that do not change the commissioning experiments or the design
NOT_DESIGN_KEYS = ("force.compensator_model",)


def _identification_experiment(p: ParamSet, excited: int, rms_v: float, period: int,
                                seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One commissioning experiment: a periodic excitation on one valve; return the records.

    As in a lab's commissioning: the table under its servo-controller with a
    low proportional gain (``IDENTIFICATION_TABLE_KP``), the force actuator
    under a low proportional force gain, a flat-spectrum periodic excitation
    (``IDENTIFICATION_PERIODS`` + 1 periods) added to the valve signal
    ``excited`` (0: table, 1: force) with the RMS ``rms_v`` (V); sensors with
    their noise. The plant's open-loop responses do not depend on these
    gains; their estimate's conditioning does.

    Returns
    -------
    inputs : ndarray, shape (n, 3)
        Table valve signal u_d (V), its modelled flow q̂ (m/s,
        :func:`~vlab.controllers.force_control.table_flow_model`), force valve
        signal u_f (V).
    outputs : ndarray, shape (n, 3)
        Table LVDT (m), load cell (N) and table accelerometer (m/s²).
    """
    dt, dtp = loop_steps(p)
    n = period * (IDENTIFICATION_PERIODS + 1)
    table_spec, force_spec = actuator_specs(p)
    sp = Specimen(build_physical(p), dt, dtp)
    arr = SensorArray(sensors(p, False), sp, n, np.random.default_rng(seed))
    i_x, i_f, i_dp = arr.index("table.lvdt"), arr.index("force.load_cell"), arr.index("table.dp_force")
    i_a = arr.index("table.acc")
    valves = (ServoValve(table_spec, dt), ServoValve(force_spec, dt))
    flow_model = table_flow_model(table_spec, dt)
    excitation = np.zeros((n, 2))
    excitation[:, excited] = np.tile(
        identification.band_limited_noise(period, dt, min(200.0, 0.4 / dt), rms_v, seed=seed),
        IDENTIFICATION_PERIODS + 1)
    servo = TableServo(dataclasses.replace(table_servo_settings(p), kp=IDENTIFICATION_TABLE_KP,
                                           ki=0.0, kd=0.0), table_spec, dt)
    kf = 0.2 / max(force_spec.force_capacity_n, 1.0)
    u = np.zeros((n, 3))
    y = np.zeros((n, 3))
    ctrl, af = sp.ctrl, sp.actuator_force
    it, jf = sp.actuator_index("table"), sp.actuator_index("force")
    x_m = f_m = dp = 0.0
    for k in range(n):
        u_d = servo.step(0.0, 0.0, x_m, dp) + excitation[k, 0]
        u_f = -kf * f_m + excitation[k, 1]
        u[k] = u_d, flow_model.flow_rate(u_d, dp), u_f
        ctrl[it] = valves[0].flow_rate(u_d, af[it])
        ctrl[jf] = valves[1].flow_rate(u_f, af[jf])
        sp.advance()
        sp.sense()
        vals = arr.read(k + 1)
        x_m, f_m, dp = vals[i_x], vals[i_f], vals[i_dp]
        y[k] = x_m, f_m, vals[i_a]
    return u, y


@functools.lru_cache(maxsize=8)
def _design_cached(items: tuple) -> tuple[ForceControlDesign, tuple]:
    p = ParamSet(PARAMS, dict(items))
    return cached_design("jhu-4story", items, lambda: _identify_and_design(p))


def _identify_and_design(p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    dt, _ = loop_steps(p)
    period = int(round(IDENTIFICATION_PERIOD_S / dt))
    table, small, large = [_identification_experiment(p, excited, rms, period, seed=12345 + i)
                           for i, (excited, rms) in enumerate(IDENTIFICATION_EXPERIMENTS)]
    f, h_exp = identification.periodic_frf([table[0][:, [0, 2]], large[0][:, [0, 2]]],
                                           [table[1][:, :2], large[1][:, :2]], period, dt)
    _, h_flow = identification.periodic_frf([table[0][:, [1, 2]], small[0][:, [1, 2]]],
                                            [table[1][:, [1]], small[1][:, [1]]], period, dt)
    flow_ratio = h_flow[:, 0, 0] / h_flow[:, 0, 1]
    dsg = design_force_control(f, h_exp, flow_ratio, dt, fmax=min(200.0, 0.4 / dt),
                               gain_margin_db=p["force.gain_margin_db"],
                               phase_margin_deg=p["force.phase_margin_deg"],
                               crossover_hz=p["force.crossover_hz"])
    # the table's own response (valve V → LVDT, accelerometer), for its TVC: the table
    # experiment with the specimen on and the force actuator holding near zero force
    frf = table_frf(table[0][:, 0], table[1][:, 0], table[1][:, 2], period, dt,
                    min(200.0, 0.4 / dt))
    return dsg, (f, h_exp, flow_ratio, frf)


def design(p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    """Identify ``H_EXP`` on the virtual set-up and design C_f and C_D.

    Deterministic for given parameters (the identification's noise is seeded),
    so the result is cached in the process and on disk (:mod:`vlab.cache`).

    Returns
    -------
    design : ForceControlDesign
    identified : tuple
        ``(freq_hz, H_EXP (nf, 2, 2), Ĥ_fe,q/Ĥ_fe,uf (nf,), TableFRF)``.

    The table's controller choice and TVC gains (:data:`~vlab.loading.tvc_tuning.TUNING_KEYS`)
    are not part of the key: the experiments run under fixed commissioning gains; nor is
    what the compensator is built on (:data:`NOT_DESIGN_KEYS`).
    """
    return _design_cached(tuple(sorted((k, v) for k, v in p.values.items()
                                       if not k.startswith(TUNING_KEYS + NOT_DESIGN_KEYS))))


def table_control(p: ParamSet):
    """jhu's table controller settings: ``(TVCSettings or None, report entry)``.

    ``table.control = pid``: None and the PID gains; ``tvc`` with
    ``table.tvc_tuning = auto``: tuned on the table FRF identified at
    commissioning (:func:`design`; :func:`vlab.loading.tvc_tuning.tune`);
    ``manual``: the ``table.tvc_*`` values.
    """
    return _table_control_cached(tuple(sorted(p.values.items())))


@functools.lru_cache(maxsize=8)
def _table_control_cached(items: tuple):
    p = ParamSet(PARAMS, dict(items))
    if p["table.control"] == "pid":
        s = table_servo_settings(p)
        return None, {"control": "pid", "gains": {"kp_v_m": s.kp, "ki_v_m_s": s.ki,
                                                  "kd_v_s_m": s.kd,
                                                  "velocity_feedforward": s.velocity_feedforward,
                                                  "dp_gain_v_n": s.dp_gain},
                      "source": "the lab's parameters"}
    table_spec, _ = actuator_specs(p)
    if p["table.tvc_tuning"] == "manual":
        s = manual_settings(p, table_spec)
        return s, {"control": "tvc", "tuning": "manual",
                   "gains": TVCTuning.gains(s), "source": "the lab's table.tvc_* parameters"}
    _, identified = design(p)
    try:
        tuning = tune(identified[3], tuning_band(p), p["table.tvc_velocity_crossover_hz"])
    except ValueError as exc:
        raise InputError(f"table.tvc_tuning = auto: {exc}; set table.control=pid or "
                         f"table.tvc_tuning=manual") from None
    return tuning.settings, {"control": "tvc", "tuning": "auto", **tuning.report(),
                             "source": "tuned at commissioning on the table FRF identified with "
                                       "the specimen on (valve noise, "
                                       f"{IDENTIFICATION_PERIODS} × {IDENTIFICATION_PERIOD_S} s)"}


def force_plant_model(p: ParamSet, dsg: ForceControlDesign) -> PlantModel:
    """What the force channel's compensator is given: the closed force loop, force command → load cell.

    ``force.compensator_model = linearised`` (the default): the rig's own
    linearisation (:func:`.planning.force_loop_frf`: the specimen file over
    every joint, both oil columns, valves, C_f, C_D, the loop's sampling) on the
    design's frequency grid. On the default motion its equivalent delay at the
    structure's first mode (1.48 Hz) is 3.83 ms, the uncompensated loop as run
    3.84 ms. ``design``: the loop-shaping design's prediction
    ``C_f Ĥ/(1 + C_f Ĥ)`` on the identified ``Ĥ_fe,uf`` (continuous ``C_f``),
    4.85 ms there: a pseudo-inverse built on it leads the force by about half a
    millisecond, which the lightly damped building turns into 6.7 % RMS error at
    floor 4 (2.9 % on the linearisation).
    """
    dt, _ = loop_steps(p)
    from vlab.identification import FrequencyResponse, equivalent_delay
    loop = dsg.closed_loop
    if p["force.compensator_model"] == "linearised":
        from .planning import force_loop_frf
        f = loop.freq_hz
        loop = FrequencyResponse(f, force_loop_frf(p, f), np.ones(len(f)))
    delay = equivalent_delay(loop, 0.5, 10.0)
    return PlantModel(dt=dt, tf=loop, delay_s=max(delay, 0.0))


def table_plant_model(p: ParamSet) -> PlantModel:
    """The table's displacement loop as its compensator sees it.

    Under PID, not identified: the first-order loop of a proportional servo on
    a valve of velocity gain ``K_v`` (crossover ``ω = k_p·K_v``, delay ``1/ω``).
    Under TVC: the tuned loop predicted on the table FRF identified at
    commissioning (:func:`vlab.loading.tvc_tuning.displacement_loop`), as a
    pure delay, its phase slope over 0.5–10 Hz.
    """
    import control as ct
    dt, _ = loop_steps(p)
    if p["table.control"] == "tvc":
        from vlab.loading.table_commissioning import tvc_plant_model
        return tvc_plant_model(design(p)[1][3], table_control(p)[0], dt)
    table, _ = actuator_specs(p)
    w = p["table.kp"] * table.velocity_capacity_m_s / table.voltage_limit_v
    return PlantModel(dt=dt, tf=ct.tf([w], [1.0, w]), delay_s=1.0 / w)
