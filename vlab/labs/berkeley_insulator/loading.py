"""The loading system of berkeley-insulator.

The table rig (servo, three-variable control), its bare-table run, and the ideal table.
"""

from __future__ import annotations


import numpy as np

from vlab.loading.delay import delayed
from vlab.controllers.base import Compensator
from vlab.controllers.linear import DigitalFilter
from vlab.hybrid.displacement_partition import DisplacementPartition
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import ReferenceGenerator, ThreeVariableController, TVCSettings
from vlab.params import ParamSet
from vlab.specimen import DivergenceError, Specimen
from vlab.record import WritesColumns

from .parameters import ACTUATORS, _NO_SENSORS, actuator_specs, loop_steps
from .specimen import _check_physics_step, build_physical, sensors
from .insulator import insulator_design
from .reference import rk4_physics_step
from .table_control import table_servo_settings, table_tvc, tvc_settings  # noqa: F401 (re-exported)
from .kernels import (SERVO, TVC, bare_table_steps, disableflags_view, ideal_drive, ideal_record,
                      ideal_sense, rig_drive, rig_readings, rig_sense, table_record)


class TableRig:
    """The realistic table: platform (with or without the insulator), valve, controller, DAQ.

    Parameters
    ----------
    p : ParamSet
    n_steps : int
        Loop steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
    specimen : bool, optional
        With the insulator (False: the bare table).

    Attributes
    ----------
    x_meas, a_meas, dp_meas : float
        The latest LVDT (m), accelerometer (m/s²) and differential-pressure
        force (N) readings.
    u : float
        The last servo-valve command, V.
    kernel : tuple
        What the kernels of :mod:`.kernels` take (the same arrays as the methods use).
    """

    def __init__(self, p: ParamSet, n_steps: int, rng: np.random.Generator, specimen: bool = True):
        dt, dtp = loop_steps(p)
        if specimen:
            _check_physics_step(p, insulator_design(p))
        self.dt = dt
        self.specimen = Specimen(build_physical(p, specimen=specimen), dt, dtp)
        (self.act_spec,) = actuator_specs(p)
        self.valve = ServoValve(self.act_spec, dt)
        self.sensors = SensorArray(sensors(p, False, specimen), self.specimen, n_steps, rng)
        s = self.sensors
        self.i_x, self.i_a, self.i_dp = s.index("table.lvdt"), s.index("table.acc"), s.index("table.dp_force")
        self.i_act = self.specimen.actuator_index("table")
        self.mode = p["table.control"]
        self._tvc = self._servo = self._ref = None
        if self.mode == "tvc":
            self._tvc = ThreeVariableController(table_tvc(p), self.act_spec, dt)
        else:
            self._servo = TableServo(table_servo_settings(p), self.act_spec, dt)
            self._ref = ReferenceGenerator(dt)
        # the controller not in use: an inert one, so that the kernel's types do not depend on the mode
        servo = self._servo or TableServo(TableServoSettings(kp=0.0), self.act_spec, dt)
        ref = self._ref or self._tvc.reference
        tvc = self._tvc or _InertTVC(dt)
        #: x_meas, a_meas, dp_meas, u
        self.signals = np.zeros(4)
        d = self.specimen.data
        self._disableflags = disableflags_view(self.specimen.model)
        self.kernel = (servo.kernel, ref.kernel, tvc.kernel, self.valve.kernel, self.sensors.kernel,
                       self.specimen.kernel, TVC if self._tvc is not None else SERVO,
                       np.array([self.i_x, self.i_a, self.i_dp, self.i_act], dtype=np.int64),
                       self._disableflags, _NO_SENSORS, d.ctrl, d.actuator_force, self.signals,
                       d.actuator_length, d.actuator_velocity)

    x_meas = property(lambda self: float(self.signals[0]), doc="The latest LVDT reading, m.")
    a_meas = property(lambda self: float(self.signals[1]),
                      doc="The latest table accelerometer reading, m/s².")
    dp_meas = property(lambda self: float(self.signals[2]),
                       doc="The latest differential-pressure force reading, N.")
    u = property(lambda self: float(self.signals[3]), doc="The last servo-valve command, V.")

    def drive(self, x_cmd: float) -> None:
        """Servo-valve command for a displacement command due at the end of the step.

        Parameters
        ----------
        x_cmd : float
            Displacement command, m.
        """
        rig_drive(self.kernel, x_cmd)

    def measure(self, k: int) -> np.ndarray:
        """Refresh the sensors after the physics step; return the DAQ values.

        Parameters
        ----------
        k : int
            Sample index of the sensor noise (the end of step ``k − 1``).
        """
        rig_sense(self.kernel)
        v = self.sensors.read(k)            # (where a sensor fault is installed)
        rig_readings(self.kernel)
        return v


class _InertTVC:
    """The kernel of a :class:`ThreeVariableController` with every gain zero (never stepped)."""

    def __init__(self, dt: float):
        self.reference = ReferenceGenerator(dt)
        self.kernel = (self.reference.kernel, DigitalFilter.gain_only(0.0).kernel, np.zeros(9),
                       np.zeros(4))


_BARE_CACHE: dict = {}
_BARE_KEYS = ("table.", "hydraulics.", "loop.", "sensors.")


def bare_table_simulate(p: ParamSet, command: np.ndarray, seed: int = 0) -> np.ndarray:
    """Run the bare table (no specimen) on a displacement command history.

    What the seed did to identify its error function ("RTHS runs conducted on
    the bare shaking table"); this is ``plant.simulate`` of the table channel.
    Results are cached per table parameters and command.

    Parameters
    ----------
    p : ParamSet
    command : ndarray
        Displacement command at every loop step, m (``command[k]`` due at the
        end of step k).
    seed : int, optional
        Seed of the sensor noise.

    Returns
    -------
    ndarray
        The LVDT reading at the end of every step, m.
    """
    import hashlib
    cmd = np.ascontiguousarray(command, float)
    items = tuple(sorted((k, v) for k, v in p.values.items() if k.startswith(_BARE_KEYS)))
    key = (items, hashlib.sha1(cmd.tobytes()).hexdigest(), seed)
    if key in _BARE_CACHE:
        return _BARE_CACHE[key].copy()
    n = cmd.size
    rig = TableRig(p, n, np.random.default_rng(seed), specimen=False)
    out = np.empty(n)
    done = bare_table_steps(rig.kernel, cmd, out)
    if done < n:
        raise DivergenceError(rig.specimen.divergence_message())
    if len(_BARE_CACHE) > 32:
        _BARE_CACHE.clear()
    _BARE_CACHE[key] = out
    return out.copy()


class TableLoading(WritesColumns):
    """The realistic loading system: compensator, table controller, table, DAQ.

    Parameters
    ----------
    p : ParamSet
    compensator : Compensator
        On the table's command path (target → command), reset already.
    n_steps : int
    rng : numpy.random.Generator
    """

    def __init__(self, p: ParamSet, compensator: Compensator, n_steps: int,
                 rng: np.random.Generator):
        self.rig = TableRig(p, n_steps, rng)
        self.specimen = self.rig.specimen
        self.compensator = compensator
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, (self.rig.act_spec,))
        s = self.rig.sensors
        self._i = [s.index(c) for c in ("insulator.load_cell", "insulator.top_acc",
                                        "insulator.strain_a", "insulator.strain_b")]
        self._i_hold = self.specimen.sensor_index("holddown") + 1
        #: the DAQ positions of load cell, top accelerometer, strain gauges a, b, then the
        #: hold-down moment's index in ``sensordata`` (:func:`.kernels.table_measure`)
        self.channels = np.array(self._i + [self._i_hold], dtype=np.int64)
        self.interface = np.zeros(1)
        #: the table target and command of the last step, m
        self.signals = np.zeros(2)
        self._cols: list[int] = []

    target = property(lambda self: float(self.signals[0]), doc="The last table target, m.")
    command = property(lambda self: float(self.signals[1]), doc="The last table command, m.")

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_measured",
                "table.acc_true", "table.valve_v", "insulator.load_cell",
                "insulator.top_acc_measured", "insulator.strain_a", "insulator.strain_b",
                "insulator.top_acc_true", "insulator.strain_true", "table.holddown_moment",
                "table.stroke", "table.velocity", "table.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the table target, then the controller's valve command.

        Parameters
        ----------
        n : int
            Step index.
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``[table displacement target]``, m.
        """
        sig = self.signals
        sig[0] = targets[0]
        sig[1] = self.compensator.step(t, sig[0], self.rig.signals[0])
        rig_drive(self.rig.kernel, sig[1])

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface value is ``f = −(load cell)``, the insulator's force.

        Parameters
        ----------
        n : int
            Step index.

        Returns
        -------
        ndarray
            ``[f]``, N.
        """
        v = self.rig.measure(n + 1)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator state of step ``n``.

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of the step.
        """
        table_record(self.rig.kernel, self.channels, self.signals, self._record_columns, row)

    def compiled_steps(self, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None for a configuration without kernels.

        Parameters
        ----------
        partition : DisplacementPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """Stroke, velocity and force capacities of the table actuator.

        Parameters
        ----------
        t : float
            Time, s (for the message).

        Returns
        -------
        str or None
            Why to stop.
        """
        return self.interlocks.check(t)


class IdealTableLoading(WritesColumns):
    """The ideal table: it reproduces the support top's acceleration exactly.

    The insulator is simulated in the table's frame (MuJoCo RK4): the table's
    acceleration ``a`` acts as the apparent gravity ``−a`` along x, its mean
    over the step while the physics advances and its end value when the
    sensors are read, which also makes the accelerometers read absolute
    acceleration. ``a`` is the ground acceleration plus the support's relative
    acceleration extrapolated over the step
    (:meth:`DisplacementPartition.interface_acceleration`). Sensors are exact.

    Parameters
    ----------
    p : ParamSet
    partition : DisplacementPartition
        The partition whose interface acceleration the table reproduces.
    n_steps : int
        Loop steps of the run.
    """

    def __init__(self, p: ParamSet, partition: DisplacementPartition, n_steps: int):
        dt, _ = loop_steps(p)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, rk4_physics_step(p),
                                 integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        s = self.sensors
        self._i = [s.index(c) for c in ("insulator.load_cell", "insulator.top_acc",
                                        "insulator.strain_a", "insulator.strain_b")]
        self.partition = partition
        self._opt = self.specimen.model.opt
        self.gravity = self._opt.gravity
        self.interface = np.zeros(1)
        #: the table target (m), the imposed acceleration's mean over the step and end value (m/s²)
        self.signals = np.zeros(3)
        self._cols: list[int] = []
        #: what the kernels of :mod:`.kernels` take (:func:`.kernels.ideal_drive`)
        self.kernel = (partition.kernel, self.sensors.kernel, self.specimen.kernel, self.gravity,
                       disableflags_view(self.specimen.model), _NO_SENSORS,
                       np.array(self._i, dtype=np.int64), self.signals)

    target = property(lambda self: float(self.signals[0]), doc="The last table target, m.")

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_measured",
                "table.acc_true", "insulator.load_cell", "insulator.top_acc_measured",
                "insulator.strain_a", "insulator.strain_b"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Impose the table's mean acceleration over the step.

        Parameters
        ----------
        n : int
            Step index.
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``[table displacement target]``, m (recorded only).
        """
        ideal_drive(self.kernel, n, targets[0])

    def measure(self, n: int) -> np.ndarray:
        """Exact readings at the end of the step; ``f = −(load cell)``.

        Parameters
        ----------
        n : int
            Step index.

        Returns
        -------
        ndarray
            ``[f]``, N.
        """
        ideal_sense(self.kernel)
        v = self.sensors.read(n + 1)        # (where a sensor fault is installed)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target = command = measured; the imposed acceleration; the insulator's sensors.

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of the step.
        """
        ideal_record(self.kernel, self._record_columns, row)

    def compiled_steps(self, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None for a configuration without kernels.

        Parameters
        ----------
        partition : DisplacementPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import ideal_block
        return ideal_block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return None


class PureDelayTableLoading(IdealTableLoading):
    """The ideal table a pure delay τ late (``table.model = pure-delay``).

    The acceleration imposed on the insulator over a step is the ideal
    table's of ``t − τ`` (its mean over the step and its end value, linear
    interpolation between steps, rest before 0); sensors exact. What the
    stability prediction assumes. Stroke, velocity and force are the
    kinematic ones of an ideal table: the target displacement delayed, its
    difference quotient, and the platform's inertia plus the load cell.

    Parameters
    ----------
    p : ParamSet
    partition : DisplacementPartition
    n_steps : int
    delay_s : float
        τ, s (≥ 0).
    """

    def __init__(self, p: ParamSet, partition: DisplacementPartition, n_steps: int,
                 delay_s: float):
        super().__init__(p, partition, n_steps)
        self.dt = loop_steps(p)[0]
        self.delay_steps = float(delay_s) / self.dt
        self.hist = np.zeros((n_steps + 2, 3))           # mean acc, end acc, target
        self.m_platform = p["table.platform_mass"]
        self.x = self.v = self.f = 0.0

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return super().columns() + ["table.stroke", "table.velocity", "table.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """The ideal table's step, stored; the delayed one imposed."""
        super().drive(n, t, targets)
        sig = self.signals
        self.hist[n + 1] = sig[1], sig[2], sig[0]
        j = n + 1 - self.delay_steps
        sig[1], sig[2] = delayed(self.hist, j, 0), delayed(self.hist, j, 1)
        self.gravity[0] = -sig[1]
        x_prev = self.x
        self.x = delayed(self.hist, j, 2)
        self.v = (self.x - x_prev) / self.dt

    def record(self, n: int, row: np.ndarray) -> None:
        """The ideal table's columns, then the kinematic stroke, velocity and force."""
        super().record(n, row)
        c = self._cols
        row[c[9]], row[c[10]] = abs(self.x), abs(self.v)
        row[c[11]] = abs(self.m_platform * self.signals[2] + row[c[5]])

    def compiled_steps(self, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
        """None: the delay is applied step by step in Python."""
        return None
