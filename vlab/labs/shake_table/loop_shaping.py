"""A shake-table lab's force channel under loop shaping: ``CH.controller = "loop-shaping"``.

The force loop of seed 001 (Stehman & Nakata): a force controller ``C_f``
shaped on the force actuator's identified plant for a gain crossover and
margins, plus the decoupling controller ``C_D`` that feeds the table valve's
modelled flow to the force valve (:mod:`vlab.controllers.force_control`),

    u_f = C_f (f_c − f_m) + C_D q̂(u_d, F_table),

instead of the kind's default effective-force loop
(:mod:`vlab.controllers.effective_force`, which needs a piston velocity
sensor; this loop needs none).

Commissioning (:func:`design`): three experiments on the lab's rig — the
table under its PID servo at :data:`IDENTIFICATION_TABLE_KP`, the force
actuator under a low proportional force gain, periodic valve noise
(:data:`IDENTIFICATION_PERIODS` × :data:`IDENTIFICATION_PERIOD_S` after a
transient period) on the table valve, then twice on the force valve
(:data:`IDENTIFICATION_EXPERIMENTS`) — give the MIMO plant ``H_EXP`` on which
``C_f`` and ``C_D`` are designed, and the table's own FRF, on which its TVC
is tuned (``table.tvc_tuning = auto``, :func:`table_control`).

What the force channel's compensator is given (``CH.compensator_model``,
:func:`force_plant_model`): the rig's own linearisation of the closed force
loop (:func:`force_loop_frf`, ``linearised``) or the design's prediction
``C_f Ĥ/(1 + C_f Ĥ)`` (``design``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib

import numpy as np

from vlab import identification
from vlab.cache import cached_design
from vlab.controllers.base import PlantModel
from vlab.controllers.force_control import (DecouplingController, ForceControlDesign,
                                            design_force_control, table_flow_model)
from vlab.controllers.linear import DigitalFilter, filter_step
from vlab.errors import InputError
from vlab.jit import njit
from vlab.loading.hydraulics import ServoValve, servo_valve_flow
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo
from vlab.loading.tvc_tuning import TUNING_KEYS, TVCTuning, table_frf, tune
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen

__all__ = ["CONTROLLERS", "controller_params", "is_loop_shaping", "design", "table_control",
           "force_plant_model", "force_loop_frf", "force_loop_entry", "LoopShapingForceLoop",
           "loop_shaping_step"]

#: the force channel's controllers
CONTROLLERS = ("effective-force", "loop-shaping")
#: identification: one excitation period, s, and the periods averaged after a transient one
IDENTIFICATION_PERIOD_S = 8.192
IDENTIFICATION_PERIODS = 10
#: the commissioning experiments: (valve excited — 0 table, 1 force —, excitation RMS, V).
#: The force loop is designed on the first and the last; the decoupler on the first two: the
#: force stays near zero in the second, as it does where the decoupler works
IDENTIFICATION_EXPERIMENTS = ((0, 0.3), (1, 0.01), (1, 0.2))
#: table P gain during identification, V/m: a low commissioning gain leaves the excitation its
#: low-frequency power (a stiff loop suppresses it and ill-conditions the MIMO estimate)
IDENTIFICATION_TABLE_KP = 300.0


def controller_params(c: str) -> tuple[Param, ...]:
    """``CH.controller`` and the loop-shaping design's settings (``CH.crossover_hz`` …).

    Parameters
    ----------
    c : str
        The force channel's name.
    """
    return (
        Param(f"{c}.controller", "effective-force", "-",
              "force loop: effective-force (CH.bandwidth_hz, velocity compensation; needs the "
              "piston velocity sensor) or loop-shaping (C_f + decoupling C_D designed at "
              "commissioning on the identified plant, seed 001)", choices=CONTROLLERS),
        Param(f"{c}.crossover_hz", 30.0, "Hz", "loop-shaping: wanted gain crossover of the "
              "force loop (lowered if the margins require it)", minimum=0.5),
        Param(f"{c}.gain_margin_db", 8.0, "dB", "loop-shaping: required gain margin",
              minimum=1.0),
        Param(f"{c}.phase_margin_deg", 50.0, "deg", "loop-shaping: required phase margin",
              minimum=10.0, maximum=89.0),
        Param(f"{c}.decoupling", True, "-", "loop-shaping: use the decoupling controller C_D"),
        Param(f"{c}.compensator_model", "linearised", "-",
              "loop-shaping: closed force loop the channel's compensator is built on: the rig's "
              "linearisation (force_loop_frf) or the design's prediction on the identified plant",
              choices=("linearised", "design")),
    )


def is_loop_shaping(lab, p: ParamSet) -> bool:
    """Whether the lab's force channel runs the loop-shaping controller.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    return bool(lab.force_channel) and p[f"{lab.force_channel}.controller"] == "loop-shaping"


def _identification_experiment(lab, p: ParamSet, excited: int, rms_v: float, period: int,
                                seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One commissioning experiment (module docstring); ``(inputs, outputs)``, shape (n, 3) each.

    Inputs: table valve signal u_d (V), its modelled flow q̂ (m/s), force valve
    signal u_f (V); outputs: table LVDT (m), load cell (N), table accelerometer (m/s²).
    """
    from .loading import table_servo_settings
    from .specimen import actuator_specs, build_physical, integrator_name, sensors
    cfg, c = lab.cfg, lab.force_channel
    dt, dtp = lab.loop_steps(p)
    n = period * (IDENTIFICATION_PERIODS + 1)
    table_spec, force_spec = actuator_specs(cfg, p)
    spec = build_physical(cfg, p)
    sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    arr = SensorArray(sensors(cfg, p, False), sp, n, np.random.default_rng(seed))
    i_x, i_f, i_dp = arr.index("table.lvdt"), arr.index(f"{c}.load_cell"), arr.index("table.dp_force")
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
    it, jf = sp.actuator_index("table"), sp.actuator_index(c)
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


def _identify_and_design(lab, p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    c = lab.force_channel
    dt, _ = lab.loop_steps(p)
    period = int(round(IDENTIFICATION_PERIOD_S / dt))
    table, small, large = [_identification_experiment(lab, p, excited, rms, period, seed=12345 + i)
                           for i, (excited, rms) in enumerate(IDENTIFICATION_EXPERIMENTS)]
    f, h_exp = identification.periodic_frf([table[0][:, [0, 2]], large[0][:, [0, 2]]],
                                           [table[1][:, :2], large[1][:, :2]], period, dt)
    _, h_flow = identification.periodic_frf([table[0][:, [1, 2]], small[0][:, [1, 2]]],
                                            [table[1][:, [1]], small[1][:, [1]]], period, dt)
    flow_ratio = h_flow[:, 0, 0] / h_flow[:, 0, 1]
    dsg = design_force_control(f, h_exp, flow_ratio, dt, fmax=min(200.0, 0.4 / dt),
                               gain_margin_db=p[f"{c}.gain_margin_db"],
                               phase_margin_deg=p[f"{c}.phase_margin_deg"],
                               crossover_hz=p[f"{c}.crossover_hz"])
    # the table's own response (valve V → LVDT, accelerometer), for its TVC: the table
    # experiment with the specimen on and the force actuator holding near zero force
    frf = table_frf(table[0][:, 0], table[1][:, 0], table[1][:, 2], period, dt,
                    min(200.0, 0.4 / dt))
    return dsg, (f, h_exp, flow_ratio, frf)


def _key(lab, p: ParamSet) -> tuple:
    text = hashlib.sha256(lab.path.read_bytes()).hexdigest() if lab.path.exists() else ""
    spec = lab.cfg.specimen_path
    mjcf_text = hashlib.sha256(spec.read_bytes()).hexdigest() if spec.exists() else ""
    skip = TUNING_KEYS + (f"{lab.force_channel}.compensator_model",
                          f"{lab.force_channel}.decoupling")
    return (str(lab.path), text, mjcf_text) + tuple(
        sorted((k, v) for k, v in p.values.items() if not k.startswith(skip)))


@functools.lru_cache(maxsize=8)
def _design_cached(lab, key: tuple) -> tuple[ForceControlDesign, tuple]:
    p = ParamSet(lab.PARAMS, dict(key[3:]))
    return cached_design("shake-table-loop-shaping", key[3:] + (key[:3],),
                         lambda: _identify_and_design(lab, p))


def design(lab, p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    """Identify ``H_EXP`` on the lab's rig and design ``C_f`` and ``C_D`` (cached).

    Deterministic for given parameters, lab file and MJCF (the noise is
    seeded): cached in the process and on disk (:mod:`vlab.cache`). The
    table's controller choice and TVC gains are not part of the key (the
    experiments run under fixed commissioning gains), nor are
    ``CH.compensator_model`` and ``CH.decoupling`` (the design is the same;
    they choose what is used of it).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    Returns
    -------
    design : ForceControlDesign
    identified : tuple
        ``(freq_hz, H_EXP (nf, 2, 2), Ĥ_fe,q/Ĥ_fe,uf (nf,), TableFRF)``.
    """
    return _design_cached(lab, _key(lab, p))


def table_control(lab, p: ParamSet):
    """The table controller's settings and report entry, TVC tuned on :func:`design`'s table FRF.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    return _table_control_cached(lab, _key(lab, p), tuple(sorted(
        (k, v) for k, v in p.values.items() if k.startswith(TUNING_KEYS))))


@functools.lru_cache(maxsize=8)
def _table_control_cached(lab, key: tuple, tuning_items: tuple):
    from vlab.loading.table_commissioning import pid_gains
    from .specimen import actuator_specs
    p = ParamSet(lab.PARAMS, {**dict(key[3:]), **dict(tuning_items)})
    if p["table.control"] == "pid":
        return None, {"control": "pid", "gains": pid_gains(p), "source": "the lab's parameters"}
    if p["table.tvc_tuning"] == "manual":
        from .rig import manual_tvc
        s = manual_tvc(p, actuator_specs(lab.cfg, p)[0])
        return s, {"control": "tvc", "tuning": "manual", "gains": TVCTuning.gains(s),
                   "source": "the lab's table.tvc_* parameters"}
    _, identified = design(lab, p)
    try:
        tuning = tune(identified[3], (0.5, float(p["table.tvc_band_hz"])),
                      p["table.tvc_velocity_crossover_hz"])
    except ValueError as exc:
        raise InputError(f"table.tvc_tuning = auto: {exc}; set table.control=pid or "
                         f"table.tvc_tuning=manual") from None
    return tuning.settings, {"control": "tvc", "tuning": "auto", **tuning.report(),
                             "source": "tuned at commissioning on the table FRF identified with "
                                       "the specimen on (valve noise, "
                                       f"{IDENTIFICATION_PERIODS} × {IDENTIFICATION_PERIOD_S} s)"}


def force_plant_model(lab, p: ParamSet, dsg: ForceControlDesign) -> PlantModel:
    """What the force channel's compensator is given: the closed force loop, command → load cell.

    ``CH.compensator_model = linearised``: the rig's own linearisation
    (:func:`force_loop_frf`) on the design's frequency grid; ``design``: the
    loop-shaping design's prediction ``C_f Ĥ/(1 + C_f Ĥ)`` on the identified
    ``Ĥ_fe,uf`` (continuous ``C_f``). The delay: the phase slope over 0.5–10 Hz.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    dsg : ForceControlDesign
    """
    from vlab.identification import FrequencyResponse, equivalent_delay
    dt, _ = lab.loop_steps(p)
    loop = dsg.closed_loop
    if p[f"{lab.force_channel}.compensator_model"] == "linearised":
        f = loop.freq_hz
        loop = FrequencyResponse(f, force_loop_frf(lab, p, f), np.ones(len(f)))
    delay = equivalent_delay(loop, 0.5, 10.0)
    return PlantModel(dt=dt, tf=loop, delay_s=max(delay, 0.0))


def force_loop_frf(lab, p: ParamSet, freq_hz: np.ndarray) -> np.ndarray:
    """The closed force loop's own linearisation: force command → load cell, N/N.

    The rig with the table's PID servo holding the table at rest and no
    compensator: the specimen file linearised over every joint
    (:func:`vlab.linearisation.linearise`), both oil columns ``F = k_h (s_p − L q)``
    on their transmissions ``L``, each piston driven by its valve's flow
    (rated flow × spool, leakage; the pressure drop linearised at zero load)
    through the spool lag and a zero-order hold; the table's PID with the
    high-passed ΔP feedback, ``C_f`` (its Tustin discretisation) on the
    load-cell error plus ``C_D`` of the table valve's model flow; the load
    cell read at the end of the step. The load cell is a joint position
    (a load-cell joint, times its scale) or the force actuator's
    ``actuatorfrc``.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    """
    import mujoco
    from vlab.identification import _evaluate
    from vlab.linearisation import actuator_moments, hydraulic_rig_matrix, linearise
    from .loading import table_servo_settings
    from .specimen import actuator_specs, build_physical
    cfg, c = lab.cfg, lab.force_channel
    dt, _ = lab.loop_steps(p)
    model = build_physical(cfg, p).compile()
    joints = [model.joint(j).name for j in range(model.njnt)]
    M, C, K = linearise(model, joints)
    L = actuator_moments(model)
    specs = actuator_specs(cfg, p)             # table, force
    names = [model.actuator(a).name for a in range(model.nu)]
    it, jf = names.index("table"), names.index(c)
    order = [specs[0] if n == "table" else specs[1] for n in names]
    kh = np.array([float(model.actuator_gainprm[a, 0]) for a in range(model.nu)])
    qa = np.array([sp.rated_flow_m3_s / sp.piston_area_m2 for sp in order])
    tv = np.array([sp.valve_time_constant_s for sp in order])
    umax = np.array([sp.voltage_limit_v for sp in order])
    sensor = model.sensor(cfg.channel["load_cell"])
    scale = cfg.channel["load_cell_scale"]
    S = mujoco.mjtSensor
    if int(sensor.type[0]) == int(S.mjSENS_JOINTPOS):
        i_lc = int(model.jnt_dofadr[int(sensor.objid[0])])
    elif int(sensor.type[0]) == int(S.mjSENS_ACTUATORFRC) and int(sensor.objid[0]) == jf:
        i_lc = -1
    else:
        raise InputError(f"{c}.controller = loop-shaping: the load cell {sensor.name!r} must be a "
                         f"jointpos (a load-cell joint) or the force actuator's actuatorfrc")
    i_tab = joints.index(cfg.table["joint"])
    st = table_servo_settings(p)
    dsg, _ = design(lab, p)
    nv, nu = M.shape[0], model.nu
    s = 2j * np.pi * np.asarray(freq_hz, float)
    z = np.exp(s * dt)
    s_t = (2.0 / dt) * (1.0 - 1.0 / z) / (1.0 + 1.0 / z)      # Tustin: the digital filters
    f_t = np.imag(s_t) / (2 * np.pi)                           # (s_t is imaginary)
    cf = _evaluate(dsg.cf, f_t)
    cd = _evaluate(dsg.decoupling, np.asarray(freq_hz, float)) if p[f"{c}.decoupling"] else 0 * s
    w_hp = 2 * np.pi * st.dp_highpass_hz
    hp = s_t / (s_t + w_hp)
    hold = (1.0 - 1.0 / z) / (s * dt)
    out = np.empty(s.size, complex)
    # unknowns: q (nv), F (nu), s_p (nu), x_v (nu), u (nu: table, force)
    n = nv + 4 * nu
    iq, iF, iu = 0, nv, nv + 3 * nu
    i_meas = iq + i_lc if i_lc >= 0 else iF + jf
    for k, sk in enumerate(s):
        A = hydraulic_rig_matrix(sk, hold[k], M, C, K, L, kh, order)
        b = np.zeros(n, complex)
        # table: u_d = −kp·x_table − k_dp·HP(F_table)  (reference at rest)
        A[iu + it, iu + it] = 1.0
        A[iu + it, iq + i_tab] = st.kp + st.ki / sk
        A[iu + it, iF + it] = st.dp_gain * hp[k]
        # force: u_f = C_f (f_c − f_m) + C_D · (model flow of u_d), f_m = scale·(q_lc or F)
        A[iu + jf, iu + jf] = 1.0
        A[iu + jf, i_meas] = cf[k] * scale
        A[iu + jf, iu + it] = -cd[k] * qa[it] / ((tv[it] * sk + 1.0) * umax[it])
        b[iu + jf] = cf[k]
        w = np.linalg.solve(A, b)
        out[k] = z[k] * scale * w[i_meas]
    return out


def force_loop_entry(dsg: ForceControlDesign, plant: PlantModel) -> dict:
    """The report's ``force_loop`` entry: the design's margins, crossover, fits and delay.

    Parameters
    ----------
    dsg : ForceControlDesign
    plant : PlantModel
        What the compensator is given (:func:`force_plant_model`).
    """
    return {"gain_margin_db": round(dsg.gain_margin_db, 2),
            "phase_margin_deg": round(dsg.phase_margin_deg, 1),
            "crossover_hz": round(dsg.crossover_hz, 2),
            "predicted_delay_ms": round(plant.delay_s * 1e3, 2),
            "plant_fit_error_pct": round(dsg.plant_fit_error_pct, 1),
            "decoupling_fit_error_pct": round(dsg.decoupling_fit_error_pct, 1)}


class LoopShapingForceLoop:
    """``u_f = C_f (f_c − f_m) + C_D q̂(u_d, F_table)`` each step (module docstring).

    Parameters
    ----------
    dsg : ForceControlDesign
    table_spec : HydraulicActuatorSpec
        The table actuator (the decoupler's flow model).
    dt : float
        Loop step, s.
    decoupling : bool
        With ``C_D``.
    """

    def __init__(self, dsg: ForceControlDesign, table_spec, dt: float, decoupling: bool):
        self.cf = DigitalFilter.from_tf(dsg.cf, dt)
        self.cd = DecouplingController(dsg.decoupling, table_spec, dt) if decoupling else None
        cd = self.cd or DecouplingController.inert(table_spec, dt)
        #: what :func:`loop_shaping_step` takes
        self.kernel = (self.cf.kernel, cd.filter.kernel, cd.valve.kernel, self.cd is not None)

    def step(self, f_command: float, f_meas: float, u_d: float, dp_meas: float) -> float:
        """Force valve signal, V (:func:`loop_shaping_step`)."""
        return loop_shaping_step(self.kernel, f_command, f_meas, u_d, dp_meas)


@njit
def loop_shaping_step(kernel, f_command: float, f_meas: float, u_d: float, dp_meas: float) -> float:
    """One step of :class:`LoopShapingForceLoop`: the force valve signal, V.

    Parameters
    ----------
    kernel : tuple
        :attr:`LoopShapingForceLoop.kernel`.
    f_command, f_meas : float
        Force command and load cell, N.
    u_d : float
        The table valve's signal, V.
    dp_meas : float
        The table's measured oil-column force, N.
    """
    cf, cd_filter, cd_valve, decoupling = kernel
    u_f = filter_step(cf, f_command - f_meas)
    if decoupling:
        u_f += filter_step(cd_filter, servo_valve_flow(cd_valve, u_d, dp_meas))
    return u_f
