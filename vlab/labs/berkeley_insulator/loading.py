"""The loading system of berkeley-insulator.

The table rig (servo, three-variable control), its bare-table run, and the ideal table.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.hybrid.displacement_partition import DisplacementPartition
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import ReferenceGenerator, ThreeVariableController, TVCSettings
from vlab.params import ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

from .parameters import ACTUATORS, _NO_SENSORS, actuator_specs, loop_steps
from .specimen import _check_physics_step, build_physical, sensors
from .insulator import insulator_design
from .reference import rk4_physics_step


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """Gains of the displacement (PID) table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TableServoSettings
    """
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def tvc_settings(p: ParamSet) -> TVCSettings:
    """Gains of the three-variable table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TVCSettings
    """
    (act,) = actuator_specs(p)
    return TVCSettings.from_actuator(
        act, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        dp_gain=p["table.tvc_dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"],
        velocity_crossover_hz=p["table.tvc_velocity_crossover_hz"])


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
            self._tvc = ThreeVariableController(tvc_settings(p), self.act_spec, dt)
        else:
            self._servo = TableServo(table_servo_settings(p), self.act_spec, dt)
            self._ref = ReferenceGenerator(dt)
        self._ctrl, self._af = self.specimen.ctrl, self.specimen.actuator_force
        self._opt = self.specimen.model.opt
        self.x_meas = self.a_meas = self.dp_meas = 0.0
        self.u = 0.0

    def drive(self, x_cmd: float) -> None:
        """Servo-valve command for a displacement command due at the end of the step.

        Parameters
        ----------
        x_cmd : float
            Displacement command, m.
        """
        if self._tvc is not None:
            u = self._tvc.step(x_cmd, self.x_meas, self.a_meas, self.dp_meas)
        else:
            v_r = self._ref.step(x_cmd)[1]
            u = self._servo.step(x_cmd, v_r, self.x_meas, self.dp_meas)
        self.u = u
        i = self.i_act
        self._ctrl[i] = self.valve.flow_rate(u, self._af[i])
        self._opt.disableflags |= _NO_SENSORS      # sensors are read after the step only

    def measure(self, k: int) -> np.ndarray:
        """Refresh the sensors after the physics step; return the DAQ values.

        Parameters
        ----------
        k : int
            Sample index of the sensor noise (the end of step ``k − 1``).
        """
        self._opt.disableflags &= ~_NO_SENSORS
        self.specimen.sense()
        v = self.sensors.read(k)
        self.x_meas, self.a_meas, self.dp_meas = v[self.i_x], v[self.i_a], v[self.i_dp]
        return v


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
    adv = rig.specimen.advance
    for k in range(n):
        rig.drive(cmd[k])
        adv()
        rig.measure(k + 1)
        out[k] = rig.x_meas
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
        self.interface = np.zeros(1)
        self.target = self.command = 0.0
        self._cols: list[int] = []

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
        self.target = targets[0]
        self.command = self.compensator.step(t, self.target, self.rig.x_meas)
        self.rig.drive(self.command)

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
        rig = self.rig
        v, tv = rig.sensors.values, rig.sensors.true_values
        d = self.specimen.data
        i = rig.i_act
        ilc, itop, isa, isb = self._i
        c = self._cols
        row[c[0]] = self.target
        row[c[1]] = self.command
        row[c[2]] = rig.x_meas
        row[c[3]] = rig.a_meas
        row[c[4]] = tv[rig.i_a]
        row[c[5]] = rig.u
        row[c[6]] = v[ilc]
        row[c[7]] = v[itop]
        row[c[8]] = v[isa]
        row[c[9]] = v[isb]
        row[c[10]] = tv[itop]
        row[c[11]] = tv[isa]
        row[c[12]] = self.specimen.sensordata[self._i_hold]
        row[c[13]] = d.actuator_length[i]
        row[c[14]] = d.actuator_velocity[i]
        row[c[15]] = d.actuator_force[i]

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
        self.target = 0.0
        self._acc_end = 0.0
        self._cols: list[int] = []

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
        self.target = targets[0]
        mean, self._acc_end = self.partition.interface_acceleration(n)
        self.gravity[0] = -mean
        self._opt.disableflags |= _NO_SENSORS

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
        self.gravity[0] = -self._acc_end
        self._opt.disableflags &= ~_NO_SENSORS
        self.specimen.sense()
        v = self.sensors.read(n + 1)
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
        v = self.sensors.values
        a = self._acc_end
        c, i = self._cols, self._i
        row[c[0]] = row[c[1]] = row[c[2]] = self.target
        row[c[3]] = row[c[4]] = a
        row[c[5]] = v[i[0]]
        row[c[6]] = v[i[1]]
        row[c[7]] = v[i[2]]
        row[c[8]] = v[i[3]]

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
            Time, s.
        """
        return None
