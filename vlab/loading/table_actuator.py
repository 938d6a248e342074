"""A shake table plus a force actuator at the specimen's top, for the unified partition.

The loading system of :class:`~vlab.hybrid.unified.UnifiedPartition` (ub-3story's, and
the shake-table kind's ``partition.type = "unified"``): the table follows the
partition's displacement reference under its controller (PID or TVC,
:class:`~vlab.loading.tvc.TableController`) with the reference's velocity (and
spool-lead acceleration) fed forward (:class:`TableFeedforward`); the actuator
applies the force target through its inner loop — a series spring in
displacement control (:class:`~vlab.controllers.series_spring.SeriesSpringForceControl`)
or a force / effective-force loop on a stiff load cell
(:class:`~vlab.controllers.effective_force.EffectiveForceControl`) — after the
run's compensator (a :class:`~vlab.controllers.cross_compensation.CrossCompensation`
also leads the table). The interface measured for the partition is
``[ü_2, f21, x21]``: the specimen floor's absolute acceleration, the storey shear
and drift.

The ideal loading system (:class:`IdealTableActuatorLoading`) runs the storey
alone in the table's frame, the table's acceleration and the actuator's force
imposed exactly; the pure-delay one (:class:`PureDelayLoading`) the same, each a
pure delay late.

The per-step arithmetic is in :mod:`.table_actuator_kernels`; compiled blocks
of steps in :mod:`.table_actuator_compiled`. Each lab names its own DAQ channels
(``channels``: their roles are :data:`.table_actuator_kernels.CHANNELS`) and
record columns (``labels``).
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.cross_compensation import CrossCompensation
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.loading.delay import delayed
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import Sensor, SensorArray
from vlab.record import WritesColumns
from vlab.specimen import Specimen

from .table_actuator_kernels import (ACTUATOR_TARGET, CHANNELS, F_COMMAND, SIGNALS, TABLE_TARGET,
                                     U_ACTUATOR, U_TABLE, X_REF, drive_actuator, drive_table,
                                     effective_force_command, measure_interface, record_row,
                                     series_spring_command, table_feedforward_step)

__all__ = ["TableFeedforward", "TableActuatorLoading", "IdealTableActuatorLoading",
           "PureDelayLoading", "CHANNELS"]

#: ub-3story's record labels: the actuator's channel, the specimen's floor and storey
UB_LABELS = ("actuator", "floor2", "storey2")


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
        #: what :func:`~.table_actuator_kernels.table_feedforward_step` takes: ``[Δt, τ_lead]``
        #: and the state ``[previous reference, whether there is one, previous velocity]``
        self.kernel = (np.array([self.dt, self.lead]), np.zeros(3))

    def __call__(self, x_ref: float) -> float:
        """The velocity to feed forward for this step's reference, m/s.

        Parameters
        ----------
        x_ref : float
            This step's displacement reference, m.
        """
        return table_feedforward_step(self.kernel, x_ref)


class TableActuatorLoading(WritesColumns):
    """The realistic loading system: the table under PID or TVC, the actuator in force control.

    Parameters
    ----------
    specimen : Specimen
        The physical half (table, storey, actuator and its ram).
    sensors : list of Sensor
        The DAQ, in the order its noise is drawn.
    specs : (HydraulicActuatorSpec, HydraulicActuatorSpec)
        Table and actuator.
    servo : TableController
        The table's controller.
    feed : TableFeedforward
    inner : SeriesSpringForceControl or EffectiveForceControl
        The actuator's inner loop.
    partition : UnifiedPartition
        Source of the table's displacement reference (read after ``propose``).
    ground_disp : ndarray
        The drift-free ground displacement the partition uses, m.
    compensator : Compensator
        On the actuator's command path; a :class:`CrossCompensation` also
        leads the table.
    n_steps : int
    rng : numpy.random.Generator
    channels : tuple of str
        The DAQ names of the roles :data:`CHANNELS` (default ub-3story's).
    actuators : (str, str)
        The MJCF actuators of the table and the force actuator.
    labels : (str, str, str)
        Record names of the actuator's channel, the specimen's floor and storey
        (``ACT.target`` …, ``FLOOR.acc_measured``, ``STOREY.drift_measured``).
    """

    def __init__(self, specimen: Specimen, sensors: list[Sensor], specs, servo, feed, inner,
                 partition, ground_disp: np.ndarray, compensator: Compensator, n_steps: int,
                 rng: np.random.Generator, channels: tuple = CHANNELS,
                 actuators: tuple = ("table", "actuator"), labels: tuple = UB_LABELS):
        self.partition = partition
        self.specimen = specimen
        self.table_spec, self.act_spec = specs
        dt = feed.dt
        self.dt = dt
        self.valves = (ServoValve(self.table_spec, dt), ServoValve(self.act_spec, dt))
        self.sensors = SensorArray(sensors, self.specimen, n_steps, rng)
        s = self.sensors
        self._i = {name: s.index(name) for name in s.names}
        self.servo = servo
        self.feed = feed
        self.inner = inner
        self.series = isinstance(self.inner, SeriesSpringForceControl)
        self.compensator = compensator
        self.cross = compensator if isinstance(compensator, CrossCompensation) else None
        self.ground_disp = ground_disp
        lead = self.cross.table_lead_s / dt if self.cross is not None else 0.0
        self._lead_i, self._lead_f = int(math.floor(lead)), lead - math.floor(lead)
        self.channel_names = tuple(actuators)
        self.labels = tuple(labels)
        self.interlocks = ActuatorInterlocks(self.specimen, self.channel_names,
                                             (self.table_spec, self.act_spec))
        self.i_table = self.specimen.actuator_index(actuators[0])
        self.i_act = self.specimen.actuator_index(actuators[1])
        #: DAQ position of the actuator's load cell (the compensator's measurement)
        self.i_load_cell = s.index(channels[3])
        self.interface = np.zeros(3)
        self.vals = s.values
        #: the step's signals, in the order of :data:`.table_actuator_kernels.SIGNALS`
        self.signals = np.zeros(len(SIGNALS))
        self._cols: list[int] = []
        d = self.specimen.data
        idx = np.array([s.index(name) for name in channels] + [self.i_table, self.i_act],
                       dtype=np.int64)
        #: what the kernels of :mod:`.table_actuator_kernels` take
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
        a, f, s = self.labels
        return ["table.target", "table.command", "table.measured", "table.disp_measured",
                "table.acc_true", f"{a}.target", f"{a}.command", f"{a}.measured",
                "table.valve_v", f"{a}.valve_v", f"{f}.acc_measured",
                f"{s}.drift_measured", f"{s}.shear_measured",
                "table.stroke", "table.velocity", "table.force",
                f"{a}.stroke", f"{a}.velocity", f"{a}.force"]

    def _ground_ahead(self, n: int) -> float:
        g = self.ground_disp
        j = min(n + 1 + self._lead_i, len(g) - 1)
        j2 = min(j + 1, len(g) - 1)
        return (1.0 - self._lead_f) * g[j] + self._lead_f * g[j2]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table: servo on the displacement reference; actuator: compensator, then inner loop."""
        part, v = self.partition, self.vals
        if self.cross is not None:
            x_ref = (part.table_ground_weight * self._ground_ahead(n)
                     + self.cross.table_step(part.table_disp_state))
        else:
            x_ref = part.table_disp
        drive_table(self.kernel, x_ref)
        f_meas = v[self.i_load_cell]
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
        """Compiled blocks of steps (:mod:`.table_actuator_compiled`), or None without kernels.

        Parameters
        ----------
        partition : UnifiedPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .table_actuator_compiled import block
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

    Parameters
    ----------
    specimen : Specimen
        The storey alone in the table's frame: its joint is DOF 0.
    sensors : list of Sensor
        Floor accelerometer (relative to the table here), storey drift and
        shear, in that order.
    built_mass : float
        ``m^p``, the storey's floor mass, kg.
    n_steps : int
    labels : (str, str, str)
        As :class:`TableActuatorLoading`.
    """

    def __init__(self, specimen: Specimen, sensors: list[Sensor], built_mass: float,
                 n_steps: int, labels: tuple = UB_LABELS):
        self.specimen = specimen
        self.sensors = SensorArray(sensors, self.specimen, n_steps, np.random.default_rng(0),
                                   ideal=True)
        self.m_built = built_mass
        self.qfrc = self.specimen.data.qfrc_applied
        self.labels = tuple(labels)
        self.interface = np.zeros(3)
        #: the step's table acceleration (m/s²) and force (N) (the compiled block's too)
        self.state = np.zeros(2)
        self._cols: list[int] = []

    _acc = property(lambda self: float(self.state[0]),
                    doc="The step's table acceleration, m/s².")
    _force = property(lambda self: float(self.state[1]), doc="The step's force, N.")

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        a, f, s = self.labels
        return ["table.target", "table.command", "table.measured", f"{a}.target",
                f"{a}.command", f"{a}.measured", f"{f}.acc_measured",
                f"{s}.drift_measured", f"{s}.shear_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Apply ``f_a − m^p ü_T`` (means over the step) to the storey."""
        st = self.state
        a_prev, f_prev = st[0], st[1]
        st[0], st[1] = targets[0], targets[1]
        self.qfrc[0] = 0.5 * (f_prev + st[1]) - self.m_built * 0.5 * (a_prev + st[0])

    def measure(self, n: int) -> np.ndarray:
        """Exact absolute floor acceleration, shear and drift at the end of the step."""
        st = self.state
        self.qfrc[0] = st[1] - self.m_built * st[0]
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0], self.interface[1], self.interface[2] = v[0] + st[0], v[2], v[1]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets equal commands equal measurements."""
        a, f = self.state[0], self.state[1]
        v = self.sensors.values
        vals = (a, a, a, f, f, f, v[0] + a, v[1], v[2])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:func:`.table_actuator_compiled.ideal_block`), or None.

        Parameters
        ----------
        partition : UnifiedPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .table_actuator_compiled import ideal_block
        return ideal_block(self, partition, rows, qpos, watchdogs)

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
    specimen, sensors, built_mass, n_steps, labels
        As :class:`IdealTableActuatorLoading`.
    partition : UnifiedPartition
    dt : float
        Loop step, s.
    table_mass : float
        The mass the table moves besides the specimen (platform), kg: its force column.
    delay_s : float
        τ_T, the table's delay, s (≥ 0).
    actuator_delay_s : float, optional
        τ_A, the actuator's, s (default: τ_T).
    """

    def __init__(self, specimen: Specimen, sensors: list[Sensor], built_mass: float,
                 n_steps: int, partition, dt: float, table_mass: float, delay_s: float,
                 actuator_delay_s: float | None = None, labels: tuple = UB_LABELS):
        super().__init__(specimen, sensors, built_mass, n_steps, labels)
        self.dt = float(dt)
        self.partition = partition
        self.delay_steps = float(delay_s) / self.dt
        self.actuator_delay_steps = (self.delay_steps if actuator_delay_s is None
                                     else float(actuator_delay_s) / self.dt)
        self.hist = np.zeros((n_steps + 2, 3))          # ü_T, f_a, table displacement
        self.delayed = np.zeros(2)
        self.m_platform = float(table_mass)
        self.targets = np.zeros(2)
        #: the kinematic actuators: table position and velocity, piston position and velocity
        self.kin = np.zeros(4)

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        a = self.labels[0]
        return super().columns() + ["table.stroke", "table.velocity", "table.force",
                                    f"{a}.stroke", f"{a}.velocity", f"{a}.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Store the targets due at ``t``; apply those of ``t − τ``."""
        self.targets[0], self.targets[1] = targets[0], targets[1]
        self.hist[n + 1, 0], self.hist[n + 1, 1] = targets[0], targets[1]
        self.hist[n + 1, 2] = self.partition.table_disp
        j = n + 1 - self.delay_steps
        self.delayed[0] = delayed(self.hist, j, 0)
        self.delayed[1] = delayed(self.hist, n + 1 - self.actuator_delay_steps, 1)
        k = self.kin
        x_prev = k[0]
        k[0] = delayed(self.hist, j, 2)
        k[1] = (k[0] - x_prev) / self.dt
        super().drive(n, t, self.delayed)

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets as proposed, commands and measurements as applied, kinematic actuators."""
        super().record(n, row)
        c = self._cols
        row[c[0]], row[c[3]] = self.targets[0], self.targets[1]
        drift, shear = self.sensors.values[1], self.sensors.values[2]
        k = self.kin
        x_prev = k[2]
        k[2] = k[0] + drift
        k[3] = (k[2] - x_prev) / self.dt
        f_t = self.m_platform * self.state[0] - shear
        for j, x in zip(c[9:], (abs(k[0]), abs(k[1]), abs(f_t), abs(k[2]), abs(k[3]),
                                abs(self.state[1]))):
            row[j] = x
