"""ub-3story's own analysis on the shake-table kind's unified partition (seed 000).

``vlab/labs/ub_3story/lab.toml`` is a lab file of ``kind = "shake-table"``,
``partition.type = "unified"``; the kind runs the rig, the partition and the
reference. :class:`UbAnalysis` adds only what the seed defines beyond that:

* mass splitting as the seed builds it: the specimen file's floor is the
  **whole** storey's mass and the slab is built with ``1 − alpha_m`` of it
  (:meth:`UbAnalysis.physical_model`), so ``--set partition.alpha_m=0.77``
  is the seed's case 1 on the same file;
* the channels' delays identified on the virtual set-up before the test (a
  commissioning run with band-limited noise on both references,
  :func:`identify_channels`): the report's ``loading`` entry, the plant the
  actuator's compensator is given (:meth:`UbAnalysis.force_plant`), the
  table delay of the cross-compensation (``cross.mode``), and the lab's Smith
  predictor (:class:`UnifiedSmith`);
* the report's ``demands`` (peak force and stroke of table and actuator) and
  the table's velocity feed-forward reported as the total, the P term's
  one-step lead included (``table_control``);
* ``vlab identify`` (the identified delays, the velocity-feedback test),
  ``vlab stability`` (the splitting region) and ``vlab plan`` (the kind's
  demands) — :mod:`.planning`.
"""

from __future__ import annotations

import functools
from typing import Optional

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.controllers.cross_compensation import CrossCompensation
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.controllers.smith import SmithPredictor
from vlab.labs.shake_table import unified
from vlab.labs.shake_table.seed import SeedAnalysis
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.table_actuator import TableFeedforward
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen

__all__ = ["UbAnalysis", "UnifiedSmith", "identify_channels", "channel_delays", "model_delays",
           "identification_run", "velocity_feedback_test", "table_closed_loop_tf", "IDENTIFICATION_S"]

#: length of the commissioning run that identifies the channels' delays, s
IDENTIFICATION_S = 8.0


def _peak(record, col) -> float:
    return float(np.max(np.abs(record[col]))) if col in record and record.n else 0.0


def velocity_lead(lab, p: ParamSet) -> float:
    """The table P term's one-step velocity lead ``kp·g_v·Δt`` (the kind's explicit
    ``table.velocity_feedforward`` plus it is ub's total feed-forward)."""
    from vlab.controllers.effective_force import valve_velocity_gain
    from vlab.labs.shake_table.specimen import actuator_specs
    table = actuator_specs(lab.cfg, p)[0]
    return p["table.kp"] * valve_velocity_gain(table) * lab.loop_steps(p)[0]


def table_closed_loop_tf(lab, p: ParamSet):
    """Model of the table's PID displacement loop ``x/x_ref`` (kinematic piston, spool lag).

    ``(κ (1 + τ_lead s) s + ω_t)/(τ_v s² + s + ω_t)`` with ``ω_t = kp·g_v`` and
    ``κ`` the total velocity feed-forward (``table.velocity_feedforward`` plus
    the P term's one-step lead, :func:`velocity_lead`).
    """
    import control as ct
    from vlab.controllers.effective_force import valve_velocity_gain
    from vlab.labs.shake_table.specimen import actuator_specs
    table = actuator_specs(lab.cfg, p)[0]
    w = valve_velocity_gain(table) * p["table.kp"]
    kff = p["table.velocity_feedforward"] + velocity_lead(lab, p)
    lead = table.valve_time_constant_s if p["table.valve_lead"] else 0.0
    return ct.tf([kff * lead, kff, w], [table.valve_time_constant_s, 1.0, w])


def model_delays(lab, p: ParamSet) -> tuple[Optional[float], float]:
    """Equivalent delays (phase slope, 0.5–10 Hz) of the table and actuator loop models, s.

    The table's: :func:`table_closed_loop_tf`; None under three-variable control.
    """
    from vlab.identification import equivalent_delay
    inner = equivalent_delay(unified.inner_controller(lab, p).closed_loop_tf(), 0.5, 10.0)
    if p["table.control"] != "pid":
        return None, inner
    return equivalent_delay(table_closed_loop_tf(lab, p), 0.5, 10.0), inner


def identification_run(lab, p: ParamSet, duration_s: float, seed: int = 2024,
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
    from vlab.labs.shake_table.specimen import actuator_specs, integrator_name
    cfg = lab.cfg
    dt, dtp = lab.loop_steps(p)
    n = int(round(duration_s / dt))
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, [0.3, 12.0], btype="bandpass", fs=1.0 / dt, output="sos")
    r = signal.sosfiltfilt(sos, rng.standard_normal((n + 1, 2)), axis=0)
    r /= np.std(r, axis=0)
    ramp = np.minimum(1.0, np.arange(n + 1) * dt / 0.5)[:, None]
    r *= ramp * np.array([1e-3, 20.0])
    spec = lab.build_physical(p)
    sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    arr = SensorArray(lab.analysis.sensors(lab, p, False), sp, n, rng)
    i = {nm: arr.index(nm) for nm in arr.names}
    a, f, s = unified.labels(cfg)
    table_spec, act_spec = actuator_specs(cfg, p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = unified._table_controller(lab, p)[0]
    feed = TableFeedforward(dt, table_spec.valve_time_constant_s if p["table.valve_lead"] else 0.0)
    inner = unified.inner_controller(lab, p)
    series = isinstance(inner, SeriesSpringForceControl)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index(cfg.channel["actuator"])
    v = np.zeros(len(arr.names))
    xm, fm, am = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        u_t = servo.step(r[k + 1, 0], feed(r[k + 1, 0]), v[i["table.lvdt"]], v[i["table.acc"]],
                         v[i["table.dp_force"]])
        if series:
            u_a = inner.step(r[k + 1, 1], v[i["table.lvdt"]] + v[i[f"{s}.drift"]],
                             v[i[f"{a}.lvdt"]], v[i[f"{f}.acc"]], v[i[f"{a}.dp_force"]])
        else:
            u_a = inner.step(r[k + 1, 1], v[i[f"{a}.load_cell"]], v[i[f"{a}.velocity"]],
                             v[i[f"{f}.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        xm[k], fm[k], am[k] = v[i["table.lvdt"]], v[i[f"{a}.load_cell"]], v[i["table.acc"]]
    if table_acc:
        return r[1:, 0], xm, r[1:, 1], fm, dt, am
    return r[1:, 0], xm, r[1:, 1], fm, dt


@functools.lru_cache(maxsize=16)
def _identified(lab, items: tuple) -> dict:
    from vlab.identification import equivalent_delay, h1_frf
    p = ParamSet(lab.PARAMS, dict(items))
    xr, xm, fr, fm, dt = identification_run(lab, p, IDENTIFICATION_S)
    nper = int(round(2.048 / dt))
    out = {}
    for name, u, y in (("table", xr, xm), ("actuator", fr, fm)):
        frf = h1_frf(u, y, dt, nperseg=nper, fmax=20.0)
        sel = (frf.freq_hz >= 0.5) & (frf.freq_hz <= 10.0)
        out[name] = {"delay_s": float(equivalent_delay(frf, 0.5, 10.0)),
                     "gain": float(np.mean(np.abs(frf.H[sel])))}
    return out


#: parameters of the partition and the compensators: not part of the identification's key
_NOT_HARDWARE = ("partition.alpha_l", "partition.alpha_p", "partition.force_extrapolation",
                 "partition.history_window", "partition.virtual_inertia", "partition.top_coupling",
                 "partition.top_model", "partition.top_reduced_dofs", "partition.integrator",
                 "cross.mode")


def identify_channels(lab, p: ParamSet) -> dict:
    """Identified delay (phase slope 0.5–10 Hz, s) and mean gain of each channel (cached).

    From a commissioning run on the virtual set-up (:func:`identification_run`):
    ``{"table": {"delay_s", "gain"}, "actuator": {"delay_s", "gain"}}``. Only
    the hardware and its control matter (``partition.alpha_m`` builds the
    slab); the load splitting and the formulation's options are not in the key.
    """
    keep = {k: v for k, v in p.values.items() if k not in _NOT_HARDWARE}
    return _identified(lab, tuple(sorted(keep.items())))


def channel_delays(lab, p: ParamSet) -> tuple[float, float]:
    """Identified delays of the table and the actuator, s (≥ 0)."""
    ident = identify_channels(lab, p)
    return max(0.0, ident["table"]["delay_s"]), max(0.0, ident["actuator"]["delay_s"])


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


class UbAnalysis(SeedAnalysis):
    """ub-3story's additions to the shake-table kind (see the module)."""

    from .planning import IDENT_ASSUMPTIONS as identify_assumptions
    from .planning import PLAN_ASSUMPTIONS as plan_assumptions
    from .planning import STABILITY_ASSUMPTIONS as stability_assumptions

    def identify(self, lab, p, seed=None) -> dict:
        """Both channels identified at once with the specimen on (:func:`.planning.identify`)."""
        from .planning import identify
        return identify(lab, p, seed)

    def stability(self, lab, p, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """The unified partition's critical delay and splitting region (:func:`.planning.stability`)."""
        from .planning import stability
        return stability(lab, p, compensator, seed, n_samples, scheduler)

    def plan_demands(self, lab, p, ground, dt: float):
        """Table and actuator demands, the ram's inertia and the series spring's extension
        included (:func:`.planning.plan_demands`)."""
        from .planning import plan_demands
        return plan_demands(lab, p, ground, dt)

    def params(self) -> tuple:
        """``cross.mode`` (the cross-compensation leads both channels or delays the faster) and
        ``actuator.load_cell_stiffness`` (the stiff load cell of force control)."""
        return (Param("cross.mode", "lead", "-", "cross-compensation: lead both channels by "
                      "their identified delays, or delay the faster", choices=("lead", "align")),
                Param("actuator.load_cell_stiffness", 5.0e7, "N/m", "the load cell the ram "
                      "pushes through under force and effective-force control (actuator.control; "
                      "series-spring control: the specimen file's spring)", minimum=1.0))

    def _load_cell(self, lab, p) -> Optional[float]:
        """The load cell's stiffness when it replaces the file's series spring (force loops), N/m."""
        return (None if p[f"{lab.force_channel}.control"] == "series-spring"
                else float(p[f"{lab.force_channel}.load_cell_stiffness"]))

    def sensors(self, lab, p, ideal: bool) -> list:
        """The kind's DAQ; under a force loop the load cell reads the stiff cell's force."""
        out = super().sensors(lab, p, ideal)
        k = self._load_cell(lab, p)
        if k is not None:
            import dataclasses
            name = f"{lab.force_channel}.load_cell"
            out = [dataclasses.replace(s, scale=k) if s.name == name else s for s in out]
        return out

    def run_report(self, lab, p, ideal: bool) -> dict:
        """None before the run (the seed's report has no ``structure`` entry)."""
        return {}

    def physical_model(self, lab, p, ideal: bool = False):
        """The specimen file with the storey's floor built at ``1 − alpha_m`` of its mass.

        Under a force loop (``actuator.control`` not ``series-spring``) the
        file's series spring becomes the stiff load cell ``actuator.load_cell_stiffness``.
        Every geom of the body of the storey's joint (``[specimen] joints``)
        is scaled; MuJoCo derives the body's inertia from them.
        """
        spec = super().physical_model(lab, p, ideal)
        frac = 1.0 - p["partition.alpha_m"]
        if frac != 1.0:
            body = spec.joint(lab.cfg.joints[0]).parent
            for g in body.geoms:
                g.mass = g.mass * frac
        k = self._load_cell(lab, p)
        if k is not None and not ideal:
            # the ram on a stiff load cell (its damping 2 % of critical with the ram, as the
            # file's spring: vlab.loading.hydraulics.add_ram_through_load_cell)
            import math
            model = spec.compile()
            sensor = model.sensor(lab.cfg.channel["load_cell"])
            joint = spec.joint(model.joint(int(sensor.objid[0])).name)
            ram = float(model.body_subtreemass[model.jnt_bodyid[int(sensor.objid[0])]])
            joint.stiffness[0] = k
            joint.damping[0] = 2 * 0.02 * math.sqrt(k * ram)
        return spec

    def compensators(self) -> tuple:
        """The cross-compensation of both channels' delays and the lab's Smith predictor."""
        return (CrossCompensation, UnifiedSmith)

    def force_plant(self, lab, p, compensator):
        """The actuator's loop model with its identified delay; a cross-compensation gets
        ``cross.mode`` and the table's identified delay."""
        tau_t, tau_a = channel_delays(lab, p)
        if isinstance(compensator, CrossCompensation):
            compensator.mode = p["cross.mode"]
            compensator.table_delay_s = tau_t
        return PlantModel(dt=lab.loop_steps(p)[0],
                          tf=unified.inner_controller(lab, p).closed_loop_tf(), delay_s=tau_a)

    def realistic_report(self, lab, p, info: dict, compensator) -> dict:
        """``loading``: the identified and the models' delays; ``table_control``: the total feed-forward."""
        c = lab.force_channel
        tau_t, tau_a = channel_delays(lab, p)
        model_t, model_a = model_delays(lab, p)
        info = dict(info)
        info["loading"] = {"control": p[f"{c}.control"],
                           "table_delay_ms": round(tau_t * 1e3, 3),
                           "actuator_delay_ms": round(tau_a * 1e3, 3),
                           "table_model_delay_ms": (None if model_t is None
                                                    else round(model_t * 1e3, 3)),
                           "actuator_model_delay_ms": round(model_a * 1e3, 3)}
        inner = unified.inner_controller(lab, p)
        if not isinstance(inner, SeriesSpringForceControl):
            info["loading"]["natural_velocity_damping_ns_m"] = round(
                inner.natural_velocity_damping, 2)
        entry = info.get("table_control")
        if entry and "velocity_feedforward" in entry.get("gains", {}):
            gains = dict(entry["gains"])
            gains["velocity_feedforward"] = gains["velocity_feedforward"] + velocity_lead(lab, p)
            info["table_control"] = {**entry, "gains": gains}
        return info

    def extra_report(self, lab, p, record, ideal: bool) -> dict:
        """Table and actuator demands (peak force, stroke) of the run.

        Ideal runs report the targets (table: acceleration, displacement
        reference; actuator: force; its stroke = table displacement + drift);
        realistic runs the MuJoCo actuator states.
        """
        from vlab.labs.shake_table.specimen import rigid_masses
        a = lab.force_channel
        if ideal:
            stroke = np.abs(record["unified.table_disp"] + record["interface.drift"])
            table_force = np.abs(rigid_masses(lab.cfg, p)[0] * record["table.target"]
                                 - record["interface.shear"])
            dem = {"table": {"peak_acc_m_s2": _peak(record, "table.target"),
                             "peak_stroke_m": _peak(record, "unified.table_disp"),
                             "peak_force_n": float(np.max(table_force)) if record.n else 0.0},
                   a: {"peak_force_n": _peak(record, f"{a}.target"),
                       "peak_stroke_m": float(np.max(stroke)) if record.n else 0.0}}
        else:
            dem = {"table": {"peak_acc_m_s2": _peak(record, "table.measured"),
                             "peak_stroke_m": _peak(record, "table.stroke"),
                             "peak_force_n": _peak(record, "table.force")},
                   a: {"peak_force_n": _peak(record, f"{a}.force"),
                       "peak_stroke_m": _peak(record, f"{a}.stroke")}}
        return {"demands": dem}


def velocity_feedback_test(lab, p: ParamSet, freq_hz: float = 2.0, amplitude_m: float = 0.005,
                           duration_s: float = 3.0) -> dict:
    """Move the table sinusoidally with a zero force target; measure the actuator's reaction.

    The specimen rides on the table (storey locked by its own stiffness); the
    actuator, pushing on the moving floor with a zero force target, resists
    the motion through its natural velocity feedback: ``f ≈ −c_a ẋ_p``.

    Parameters
    ----------
    lab : ShakeTableLab
        The ub-3story lab (its DAQ names).
    p : ParamSet
    freq_hz, amplitude_m : float
        Table motion.
    duration_s : float
        Length; the last two periods are evaluated.

    Returns
    -------
    dict
        ``damping_n_s_m``: the in-phase force per piston velocity (least
        squares on ``f = −c ẋ_p − m ẍ_p``), ``mass_kg``: the in-quadrature part
        as a mass, ``predicted_n_s_m``: the controller's closed form,
        ``peak_force_n``.
    """
    from vlab.labs.shake_table.loading import table_servo_settings
    from vlab.labs.shake_table.specimen import actuator_specs, integrator_name
    from vlab.loading.servo import TableServo
    cfg = lab.cfg
    dt, dtp = lab.loop_steps(p)
    n = int(round(duration_s / dt))
    t = dt * np.arange(n + 1)
    w = 2 * np.pi * freq_hz
    x_ref = amplitude_m * np.minimum(1.0, t / 0.5) * np.sin(w * t)
    spec = lab.build_physical(p)
    sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    arr = SensorArray(lab.analysis.sensors(lab, p, False), sp, n, np.random.default_rng(0),
                      ideal=True)
    i = {nm: arr.index(nm) for nm in arr.names}
    a, fl, s = unified.labels(cfg)
    table_spec, act_spec = actuator_specs(cfg, p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = TableServo(table_servo_settings(p), table_spec, dt)
    feed = TableFeedforward(dt, table_spec.valve_time_constant_s if p["table.valve_lead"] else 0.0)
    inner = unified.inner_controller(lab, p)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index(a)
    v = np.zeros(len(arr.names))
    f, xv, xa = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        u_t = servo.step(x_ref[k + 1], feed(x_ref[k + 1]), v[i["table.lvdt"]],
                         v[i["table.dp_force"]])
        if isinstance(inner, SeriesSpringForceControl):
            u_a = inner.step(0.0, v[i["table.lvdt"]] + v[i[f"{s}.drift"]], v[i[f"{a}.lvdt"]],
                             v[i[f"{fl}.acc"]], v[i[f"{a}.dp_force"]])
        else:
            u_a = inner.step(0.0, v[i[f"{a}.load_cell"]], v[i[f"{a}.velocity"]],
                             v[i[f"{fl}.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        f[k], xv[k], xa[k] = v[i[f"{a}.load_cell"]], v[i[f"{a}.velocity"]], v[i[f"{fl}.acc"]]
    sel = slice(n - int(round(2 / freq_hz / dt)), n)
    coef = np.linalg.lstsq(np.column_stack([-xv[sel], -xa[sel]]), f[sel], rcond=None)[0]
    pred = inner.natural_velocity_damping if hasattr(inner, "natural_velocity_damping") else 0.0
    return {"damping_n_s_m": float(coef[0]), "mass_kg": float(coef[1]), "predicted_n_s_m": pred,
            "peak_force_n": float(np.max(np.abs(f[sel])))}
