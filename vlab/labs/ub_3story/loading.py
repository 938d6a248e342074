"""The loading system of ub-3story.

The table's and the actuator's inner loops (drive, measure, record, check), and the
velocity-feedback test.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from vlab.loading.delay import delayed
from vlab.controllers.base import Compensator
from vlab.controllers.cross_compensation import CrossCompensation
from vlab.controllers.effective_force import EffectiveForceControl
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.hybrid.unified import UnifiedPartition
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import TVCSettings, TableController
from vlab.params import ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

from .kernels import (ACTUATOR_TARGET, CHANNELS, F_COMMAND, SIGNALS, TABLE_TARGET, U_ACTUATOR,
                      U_TABLE, X_REF, drive_actuator, drive_table, effective_force_command,
                      measure_interface, record_row, series_spring_command,
                      table_feedforward_step)
from .parameters import ACTUATORS, actuator_specs, loop_steps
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


class TableFeedforward:
    """Velocity (plus spool-lead acceleration) feed-forward of a table reference.

    Backward differences of the displacement reference, which is computed
    (noise-free): ``v(n+1) = (x(n+1) − x(n))/Δt`` (the mean velocity over the
    step, what an integrating valve needs) and ``v + τ_lead (v(n+1) − v(n))/Δt``.

    Parameters
    ----------
    dt : float
        Loop step, s.
    lead_s : float
        ``τ_lead``, s (the spool time constant, or 0).
    """

    def __init__(self, dt: float, lead_s: float):
        self.dt = float(dt)
        self.lead = float(lead_s)
        #: what :func:`~.kernels.table_feedforward_step` takes: ``[Δt, τ_lead]`` and the
        #: state ``[previous reference, whether there is one, previous velocity]``
        self.kernel = (np.array([self.dt, self.lead]), np.zeros(3))

    def __call__(self, x_ref: float) -> float:
        """The velocity to feed forward for this step's reference, m/s.

        Parameters
        ----------
        x_ref : float
            This step's displacement reference, m.
        """
        return table_feedforward_step(self.kernel, x_ref)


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


class TableActuatorLoading(WritesColumns):
    """The realistic loading system: the table under PID or TVC, the actuator in force control.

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

    def __init__(self, p: ParamSet, partition: UnifiedPartition, ground_disp: np.ndarray,
                 compensator: Compensator, n_steps: int, rng: np.random.Generator,
                 tvc: Optional[TVCSettings] = None):
        dt, dtp = loop_steps(p)
        self.dt = dt
        self.partition = partition
        self.specimen = Specimen(build_physical(p, ideal=False), dt, dtp)
        self.table_spec, self.act_spec = actuator_specs(p)
        self.valves = (ServoValve(self.table_spec, dt), ServoValve(self.act_spec, dt))
        self.sensors = SensorArray(sensors(p, False), self.specimen, n_steps, rng)
        s = self.sensors
        self._i = {name: s.index(name) for name in s.names}
        self.servo = table_controller(p, tvc)
        self.feed = table_feedforward(p)
        self.inner = inner_controller(p)
        self.series = isinstance(self.inner, SeriesSpringForceControl)
        self.compensator = compensator
        self.cross = compensator if isinstance(compensator, CrossCompensation) else None
        self.ground_disp = ground_disp
        lead = self.cross.table_lead_s / dt if self.cross is not None else 0.0
        self._lead_i, self._lead_f = int(math.floor(lead)), lead - math.floor(lead)
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS,
                                             (self.table_spec, self.act_spec))
        self.i_table = self.specimen.actuator_index("table")
        self.i_act = self.specimen.actuator_index("actuator")
        self.interface = np.zeros(3)
        self.vals = s.values
        #: the step's signals, in the order of :data:`.kernels.SIGNALS`
        self.signals = np.zeros(len(SIGNALS))
        self._cols: list[int] = []
        d = self.specimen.data
        idx = np.array([s.index(name) for name in CHANNELS] + [self.i_table, self.i_act],
                       dtype=np.int64)
        #: what the kernels of :mod:`.kernels` take
        self.kernel = (self.servo.kernel, self.feed.kernel, self.valves[0].kernel,
                       self.valves[1].kernel, s.kernel, idx, self.signals, d.ctrl,
                       d.actuator_force, d.actuator_length, d.actuator_velocity, self.interface)

    x_ref = property(lambda self: float(self.signals[X_REF]),
                     doc="The table's displacement reference of the step, m.")
    f_command = property(lambda self: float(self.signals[F_COMMAND]),
                         doc="The actuator's force command of the step, N.")
    u = property(lambda self: (float(self.signals[U_TABLE]), float(self.signals[U_ACTUATOR])),
                 doc="The valve commands of the step (table, actuator), V.")

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.disp_measured",
                "table.acc_true", "actuator.target", "actuator.command", "actuator.measured",
                "table.valve_v", "actuator.valve_v", "floor2.acc_measured",
                "storey2.drift_measured", "storey2.shear_measured",
                "table.stroke", "table.velocity", "table.force",
                "actuator.stroke", "actuator.velocity", "actuator.force"]

    def _ground_ahead(self, n: int) -> float:
        g = self.ground_disp
        j = min(n + 1 + self._lead_i, len(g) - 1)
        j2 = min(j + 1, len(g) - 1)
        return (1.0 - self._lead_f) * g[j] + self._lead_f * g[j2]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table: servo on the displacement reference; actuator: compensator, then inner loop."""
        part, v, i = self.partition, self.vals, self._i
        if self.cross is not None:
            x_ref = (part.table_ground_weight * self._ground_ahead(n)
                     + self.cross.table_step(part.table_disp_state))
        else:
            x_ref = part.table_disp
        drive_table(self.kernel, x_ref)
        f_meas = v[i["actuator.load_cell"]]
        f_c = self.compensator.step(t, targets[1], f_meas)
        sig = self.signals
        sig[F_COMMAND], sig[TABLE_TARGET], sig[ACTUATOR_TARGET] = f_c, targets[0], targets[1]
        if self.series:
            u_a = series_spring_command(self.kernel, self.inner.kernel, f_c)
        else:
            u_a = effective_force_command(self.kernel, self.inner.kernel, f_c)
        drive_actuator(self.kernel, u_a)

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; interface: ``[floor acceleration, shear, drift]``."""
        self.specimen.sense()
        measure_interface(self.kernel, n)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of step ``n``."""
        record_row(self.kernel, self._record_columns, row)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None for a configuration without kernels.

        Parameters
        ----------
        partition : UnifiedPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """Stroke, velocity and force capacities."""
        return self.interlocks.check(t)


class IdealTableActuatorLoading(WritesColumns):
    """The ideal loading system: table and actuator impose their targets exactly.

    The built storey is simulated in the table's frame: the table acceleration
    acts as the inertial load ``−m^p ü_T`` and the actuator force is applied
    exactly, both as their mean over the step (trapezoidal hold) while the
    physics advances, and at their end-of-step values when the sensors are
    read. Sensors are exact and undelayed.
    """

    def __init__(self, p: ParamSet, n_steps: int):
        dt, dtp = loop_steps(p)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.m_built = built_mass(p)
        self.qfrc = self.specimen.data.qfrc_applied
        self.interface = np.zeros(3)
        self._acc = 0.0
        self._force = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "actuator.target",
                "actuator.command", "actuator.measured", "floor2.acc_measured",
                "storey2.drift_measured", "storey2.shear_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Apply ``f_a − m^p ü_T`` (means over the step) to the storey."""
        a_prev, f_prev = self._acc, self._force
        self._acc, self._force = targets[0], targets[1]
        self.qfrc[0] = 0.5 * (f_prev + self._force) - self.m_built * 0.5 * (a_prev + self._acc)
        
    def measure(self, n: int) -> np.ndarray:
        """Exact absolute floor acceleration, shear and drift at the end of the step."""
        self.qfrc[0] = self._force - self.m_built * self._acc
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0], self.interface[1], self.interface[2] = v[0] + self._acc, v[2], v[1]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets equal commands equal measurements."""
        a, f = self._acc, self._force
        v = self.sensors.values
        vals = (a, a, a, f, f, f, v[0] + a, v[1], v[2])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """An ideal loading system has no limits."""
        return None


class PureDelayLoading(IdealTableActuatorLoading):
    """Ideal table and actuator that impose their targets exactly, a pure delay τ late.

    ``loading.model = pure-delay``: the table acceleration and the actuator
    force applied to the storey at ``t`` are the partition's targets of
    ``t − τ_T`` and ``t − τ_A`` (linear interpolation between steps, rest
    before 0; ``τ_A = τ_T`` unless given); sensors
    exact. What the stability prediction assumes, to find the critical
    delay on the full simulation. The stroke, velocity and force columns
    are the kinematic ones of ideal actuators: the table's displacement
    reference, delayed; the actuator's piston at the floor (table plus drift);
    the table pushing its platform and the storey's shear back; the actuator
    its force.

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

    def __init__(self, p: ParamSet, partition: UnifiedPartition, n_steps: int, delay_s: float,
                 actuator_delay_s: float | None = None):
        super().__init__(p, n_steps)
        self.dt = loop_steps(p)[0]
        self.partition = partition
        self.delay_steps = float(delay_s) / self.dt
        self.actuator_delay_steps = (self.delay_steps if actuator_delay_s is None
                                     else float(actuator_delay_s) / self.dt)
        self.hist = np.zeros((n_steps + 2, 3))          # ü_T, f_a, table displacement
        self.delayed = np.zeros(2)
        self.m_platform = p["table.platform_mass"]
        self.targets = np.zeros(2)
        self.x_t = self.v_t = self.x_a = self.v_a = 0.0

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return super().columns() + ["table.stroke", "table.velocity", "table.force",
                                    "actuator.stroke", "actuator.velocity", "actuator.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Store the targets due at ``t``; apply those of ``t − τ``."""
        self.targets[0], self.targets[1] = targets[0], targets[1]
        self.hist[n + 1, 0], self.hist[n + 1, 1] = targets[0], targets[1]
        self.hist[n + 1, 2] = self.partition.table_disp
        j = n + 1 - self.delay_steps
        self.delayed[0] = delayed(self.hist, j, 0)
        self.delayed[1] = delayed(self.hist, n + 1 - self.actuator_delay_steps, 1)
        x_prev = self.x_t
        self.x_t = delayed(self.hist, j, 2)
        self.v_t = (self.x_t - x_prev) / self.dt
        super().drive(n, t, self.delayed)

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets as proposed, commands and measurements as applied, kinematic actuators."""
        super().record(n, row)
        c = self._cols
        row[c[0]], row[c[3]] = self.targets[0], self.targets[1]
        drift, shear = self.sensors.values[1], self.sensors.values[2]
        x_prev = self.x_a
        self.x_a = self.x_t + drift
        self.v_a = (self.x_a - x_prev) / self.dt
        f_t = self.m_platform * self._acc - shear
        for j, x in zip(c[9:], (abs(self.x_t), abs(self.v_t), abs(f_t), abs(self.x_a),
                                abs(self.v_a), abs(self._force))):
            row[j] = x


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
