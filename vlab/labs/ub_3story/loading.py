"""The loading system of ub-3story.

The table's and the actuator's inner loops from the parameters, the loading
systems (:mod:`vlab.loading.table_actuator`, shared with the shake-table kind's
unified partition) built from them, the pure-delay one, and the velocity-feedback test.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.effective_force import EffectiveForceControl
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.hybrid.unified import UnifiedPartition
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import TVCSettings, TableController
from vlab.params import ParamSet
from vlab.specimen import Specimen

from vlab.loading.table_actuator import (IdealTableActuatorLoading, PureDelayLoading,
                                         TableActuatorLoading, TableFeedforward)
from .parameters import actuator_specs, loop_steps
from .specimen import build_physical, built_mass, sensors


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """The table servo-controller's gains.

    The P term acts on ``x_ref(n+1) − x(n)``: a reference one step ahead of the
    measurement feeds forward ``kp·g_v·Δt`` of the velocity by itself, which
    is taken off the explicit feed-forward so that the total is
    ``table.velocity_feedforward``.
    """
    from vlab.controllers.effective_force import valve_velocity_gain
    table, _ = actuator_specs(p)
    lead = p["table.kp"] * valve_velocity_gain(table) * loop_steps(p)[0]
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"] - lead,
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def table_controller(p: ParamSet, tvc: Optional[TVCSettings]) -> TableController:
    """The table's servo-controller from ``table.control`` (TVC's settings from commissioning)."""
    table, _ = actuator_specs(p)
    return TableController(p["table.control"], table_servo_settings(p), tvc, table,
                           loop_steps(p)[0])


def inner_controller(p: ParamSet):
    """The actuator's inner loop from ``actuator.control``."""
    _, act = actuator_specs(p)
    dt, _ = loop_steps(p)
    ctl = p["actuator.control"]
    if ctl == "series-spring":
        return SeriesSpringForceControl(act, dt, p["actuator.series_stiffness"],
                                        p["actuator.displacement_bandwidth_hz"],
                                        p["actuator.velocity_feedforward"],
                                        valve_lead=p["actuator.valve_lead"],
                                        dp_gain=p["actuator.dp_gain"],
                                        dp_highpass_hz=p["actuator.dp_highpass_hz"])
    kappa = p["actuator.velocity_compensation"] if ctl == "effective-force" else 0.0
    return EffectiveForceControl(act, dt, p["actuator.force_bandwidth_hz"], kappa,
                                 valve_lead=p["actuator.valve_lead"] and ctl == "effective-force")


def table_feedforward(p: ParamSet) -> TableFeedforward:
    """The table's feed-forward from the parameters."""
    table, _ = actuator_specs(p)
    return TableFeedforward(loop_steps(p)[0],
                            table.valve_time_constant_s if p["table.valve_lead"] else 0.0)


def table_closed_loop_tf(p: ParamSet):
    """Model of the table's displacement loop ``x/x_ref`` (kinematic piston, spool lag).

    ``(κ (1 + τ_lead s) s + ω_t)/(τ_v s² + s + ω_t)`` with ``ω_t = kp·g_v``.
    """
    import control as ct
    from vlab.controllers.effective_force import valve_velocity_gain
    table, _ = actuator_specs(p)
    gv = valve_velocity_gain(table)
    w = gv * p["table.kp"]
    kff = p["table.velocity_feedforward"]
    lead = table.valve_time_constant_s if p["table.valve_lead"] else 0.0
    return ct.tf([kff * lead, kff, w], [table.valve_time_constant_s, 1.0, w])


def table_actuator_loading(p: ParamSet, partition: UnifiedPartition, ground_disp: np.ndarray,
                           compensator: Compensator, n_steps: int, rng: np.random.Generator,
                           tvc: Optional[TVCSettings] = None) -> TableActuatorLoading:
    """The realistic loading system (:class:`vlab.loading.table_actuator.TableActuatorLoading`).

    Parameters
    ----------
    p : ParamSet
    partition : UnifiedPartition
        Source of the table's displacement reference (read after ``propose``).
    ground_disp : ndarray
        The drift-free ground displacement the partition uses, m.
    compensator : Compensator
        On the actuator's command path; a :class:`CrossCompensation` also
        leads the table.
    n_steps : int
    rng : numpy.random.Generator
    tvc : TVCSettings, optional
        The table's three-variable control (``table.control = tvc``; commissioning's).
    """
    dt, dtp = loop_steps(p)
    return TableActuatorLoading(Specimen(build_physical(p, ideal=False), dt, dtp),
                                sensors(p, False), actuator_specs(p), table_controller(p, tvc),
                                table_feedforward(p), inner_controller(p), partition,
                                ground_disp, compensator, n_steps, rng)


def ideal_loading(p: ParamSet, n_steps: int) -> IdealTableActuatorLoading:
    """The ideal loading system (:class:`vlab.loading.table_actuator.IdealTableActuatorLoading`)."""
    dt, dtp = loop_steps(p)
    return IdealTableActuatorLoading(Specimen(build_physical(p, ideal=True), dt, dtp,
                                              integrator="rk4"),
                                     sensors(p, True), built_mass(p), n_steps)


def pure_delay_loading(p: ParamSet, partition: UnifiedPartition, n_steps: int, delay_s: float,
                       actuator_delay_s: float | None = None) -> PureDelayLoading:
    """The pure-delay loading system (:class:`vlab.loading.table_actuator.PureDelayLoading`).

    Parameters
    ----------
    p : ParamSet
    partition : UnifiedPartition
    n_steps : int
    delay_s : float
        τ_T, the table's delay, s (≥ 0).
    actuator_delay_s : float, optional
        τ_A, the actuator's, s (default: τ_T).
    """
    dt, dtp = loop_steps(p)
    return PureDelayLoading(Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4"),
                            sensors(p, True), built_mass(p), n_steps, partition, dt,
                            p["table.platform_mass"], delay_s, actuator_delay_s)


def velocity_feedback_test(p: ParamSet, freq_hz: float = 2.0, amplitude_m: float = 0.005,
                           duration_s: float = 3.0) -> dict:
    """Move the table sinusoidally with a zero force target; measure the actuator's reaction.

    The specimen rides on the table (storey locked by its own stiffness); the
    actuator, pushing on the moving floor with a zero force target, resists
    the motion through its natural velocity feedback: ``f ≈ −c_a ẋ_p``.

    Parameters
    ----------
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
        as a mass, ``predicted_n_s_m``: the controller's closed form.
    """
    dt, _ = loop_steps(p)
    n = int(round(duration_s / dt))
    t = dt * np.arange(n + 1)
    w = 2 * np.pi * freq_hz
    ramp = np.minimum(1.0, t / 0.5)
    x_ref = amplitude_m * ramp * np.sin(w * t)
    sp = Specimen(build_physical(p), dt, loop_steps(p)[1])
    arr = SensorArray(sensors(p, False), sp, n, np.random.default_rng(0), ideal=True)
    i = {nm: arr.index(nm) for nm in arr.names}
    table_spec, act_spec = actuator_specs(p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = TableServo(table_servo_settings(p), table_spec, dt)
    feed = table_feedforward(p)
    inner = inner_controller(p)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index("actuator")
    v = np.zeros(len(arr.names))
    f = np.zeros(n)
    xv = np.zeros(n)
    xa = np.zeros(n)
    for k in range(n):
        u_t = servo.step(x_ref[k + 1], feed(x_ref[k + 1]), v[i["table.lvdt"]],
                         v[i["table.dp_force"]])
        if isinstance(inner, SeriesSpringForceControl):
            u_a = inner.step(0.0, v[i["table.lvdt"]] + v[i["storey2.lvdt"]], v[i["actuator.lvdt"]],
                             v[i["floor2.acc"]], v[i["actuator.dp_force"]])
        else:
            u_a = inner.step(0.0, v[i["actuator.load_cell"]], v[i["actuator.velocity"]],
                             v[i["floor2.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        f[k], xv[k], xa[k] = v[i["actuator.load_cell"]], v[i["actuator.velocity"]], v[i["floor2.acc"]]
    sel = slice(n - int(round(2 / freq_hz / dt)), n)
    A = np.column_stack([-xv[sel], -xa[sel]])
    coef = np.linalg.lstsq(A, f[sel], rcond=None)[0]
    pred = inner.natural_velocity_damping if hasattr(inner, "natural_velocity_damping") else 0.0
    return {"damping_n_s_m": float(coef[0]), "mass_kg": float(coef[1]), "predicted_n_s_m": pred,
            "peak_force_n": float(np.max(np.abs(f[sel])))}
