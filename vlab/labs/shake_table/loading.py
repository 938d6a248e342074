"""The loading systems of a shake-table lab: the realistic table (and force actuator), the ideal one.

Realistic (:class:`TableLoading`): the file's table oil column driven by a
servo-valve (:class:`~vlab.loading.hydraulics.ServoValve`) under its
controller (:class:`~vlab.loading.tvc.TableController`, ``table.control``):
three-variable control tuned at commissioning (:mod:`.commissioning`; the
default), or :class:`~vlab.loading.servo.TableServo` — PID on the table LVDT,
velocity feed-forward of the reference, differential-pressure stabilisation; the
force actuator (``partition.type = "force"``) under
:class:`~vlab.controllers.effective_force.EffectiveForceControl`: a P+I loop
on its load cell whose integral cancels the leakage pole, plus the flow the
measured piston velocity draws (``κ``, with ``τ_v`` times the top floor's
measured acceleration to lead the spool), which cancels the natural velocity
feedback through which the table's motion would push on the force. Every
transducer is a :class:`~vlab.loading.sensors.Sensor` of one
:class:`~vlab.loading.sensors.SensorArray` (noise, A/D steps; faults and
watchdogs see them); :class:`~vlab.loading.interlocks.ActuatorInterlocks`
stop the test at a stroke, velocity or force capacity.

Ideal (:class:`IdealLoading`): the specimen in the table's frame (the table
welded, :func:`.specimen.build_physical`), the table's acceleration imposed
exactly as the apparent gravity ``−a`` along x — its mean over the step while
MuJoCo (RK4) advances, its end value when the sensors are read — and the
force actuator's target applied to the top floor exactly (trapezoidal mean,
``xfrc_applied``). Sensors exact.

Record columns (both): ``table.target`` — the acceleration the table is asked
for (m/s²: the displacement reference's, or ground + support top),
``table.command`` — the displacement command after any compensator (m),
``table.measured`` — the table accelerometer (m/s²), so that
``tracking.table`` is the table's acceleration tracking; ``table.disp_target``,
``table.disp_measured`` (m), ``table.acc_true`` (MuJoCo's, m/s²),
``spec.floorI.disp`` (the storeys' joints summed: floor I relative to the
table, m) and ``spec.floorI.acc`` (its accelerometer, absolute, m/s²); with
a force channel ``CH.target``/``CH.command``/``CH.measured`` (N).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.effective_force import EffectiveForceControl
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServoSettings
from vlab.loading.table import displacement_reference
from vlab.loading.tvc import TableController
from vlab.params import ParamSet
from vlab.record import WritesColumns
from vlab.specimen import Specimen

from .commissioning import table_control
from .loop_shaping import LoopShapingForceLoop, design, is_loop_shaping
from .specimen import actuator_specs, integrator_name

__all__ = ["TableLoading", "IdealLoading", "table_servo_settings", "force_loop"]


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """The table servo-controller's gains (``table.kp`` …).

    Parameters
    ----------
    p : ParamSet
    """
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def force_loop(lab, p: ParamSet) -> EffectiveForceControl:
    """The force channel's loop (``CH.bandwidth_hz``, ``CH.velocity_compensation``, ``CH.valve_lead``).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    c = lab.force_channel
    spec = actuator_specs(lab.cfg, p)[1]
    return EffectiveForceControl(spec, lab.loop_steps(p)[0], p[f"{c}.bandwidth_hz"],
                                 p[f"{c}.velocity_compensation"], valve_lead=p[f"{c}.valve_lead"])


def _storey_columns(cfg) -> list[str]:
    return [f"spec.floor{j + 1}.{q}" for j in range(len(cfg.joints)) for q in ("disp", "acc")]


class _Floors:
    """The storey joints' position addresses and the floor accelerometers' DAQ positions."""

    def __init__(self, cfg, specimen: Specimen, arr: SensorArray):
        m = specimen.model
        self.qadr = [int(m.jnt_qposadr[m.joint(j).id]) for j in cfg.joints]
        self.iacc = [arr.index(f"floor{j + 1}.acc") for j in range(len(cfg.joints))]
        #: the storeys' LVDTs in the DAQ ([specimen] lvdts), empty: the joints' positions
        self.ilvdt = [arr.index(f"floor{j + 1}.lvdt") for j in range(len(cfg.lvdts))]
        self.qpos = specimen.data.qpos
        self.values = arr.values

    def record(self, row: np.ndarray, cols: list, start: int) -> None:
        """Floor displacements (chained joints or LVDTs) and accelerations into ``row``."""
        q, v, x = self.qpos, self.values, 0.0
        for j, (a, i) in enumerate(zip(self.qadr, self.iacc)):
            x += v[self.ilvdt[j]] if self.ilvdt else q[a]
            row[cols[start + 2 * j]] = x
            row[cols[start + 2 * j + 1]] = v[i]


class _Recorded:
    """What a seed analysis records: DAQ channels as ``daq.NAME``, MJCF sensors raw.

    (:meth:`.seed.SeedAnalysis.recorded_sensors`, and on the realistic rig
    :meth:`~.seed.SeedAnalysis.recorded_mujoco`.)
    """

    def __init__(self, lab, arr: SensorArray, specimen: Specimen, raw: bool):
        names = lab.analysis.recorded_sensors(lab)
        pairs = lab.analysis.recorded_mujoco(lab) if raw else ()
        m = specimen.model
        self.columns = [f"daq.{n}" for n in names] + [c for c, _, _ in pairs]
        self.index = [arr.index(n) for n in names]
        self.raw_adr = [int(m.sensor_adr[m.sensor(name).id]) + int(k) for _, name, k in pairs]
        self.n = len(self.index) + len(self.raw_adr)
        self.values = arr.values
        self.sensordata = specimen.data.sensordata

    def record(self, row: np.ndarray, cols: list, start: int) -> None:
        """The channels' latest readings into ``row``."""
        for j, i in enumerate(self.index):
            row[cols[start + j]] = self.values[i]
        start += len(self.index)
        for j, a in enumerate(self.raw_adr):
            row[cols[start + j]] = self.sensordata[a]


class TableLoading(WritesColumns):
    """The realistic loading system (module docstring).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    partition : object
        The run's partition (its table target's velocity and acceleration are read).
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s² (n_steps + 1 samples).
    table_compensator : Compensator or None
        On the table's command path (displacement target → command).
    force_compensator : Compensator or None
        On the force channel's command path (force target → force command).
    n_steps : int
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, lab, p: ParamSet, partition, ground_acc: np.ndarray, table_compensator,
                 force_compensator, n_steps: int, rng: np.random.Generator):
        cfg = lab.cfg
        dt, dtp = lab.loop_steps(p)
        self.dt = dt
        spec = lab.analysis.physical_model(lab, p)
        self.specimen = sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
        specs = actuator_specs(cfg, p)
        self.sensors = arr = SensorArray(lab.analysis.sensors(lab, p, False), sp, n_steps, rng)
        self.floors = _Floors(cfg, sp, arr)
        self.daq = _Recorded(lab, arr, sp, raw=True)
        tvc, self.table_control = table_control(lab, p)
        self.servo = TableController(p["table.control"], table_servo_settings(p), tvc, specs[0], dt)
        self.partition = partition
        self.table_compensator = table_compensator
        self.force = cfg.channel is not None
        self.i_table = sp.actuator_index("table")
        self._i = [arr.index(n) for n in ("table.lvdt", "table.dp_force", "table.acc")]
        self._i_lc = arr.index("specimen.load_cell") if "specimen.load_cell" in arr.names else -1
        names = ("table",)
        if self.force:
            ch = lab.force_channel
            names = ("table", ch)
            self.valves = (ServoValve(specs[0], dt), ServoValve(specs[1], dt))
            #: the force loop: loop shaping (C_f + C_D) or the effective-force loop
            self.shaped = is_loop_shaping(lab, p)
            if self.shaped:
                self.force_loop = LoopShapingForceLoop(design(lab, p)[0], specs[0], dt,
                                                       p[f"{ch}.decoupling"])
            else:
                self.force_loop = force_loop(lab, p)
            self.force_compensator = force_compensator
            self.i_force = sp.actuator_index(ch)
            self._i_f = [arr.index(f"{ch}.load_cell"),
                         arr.index(f"{ch}.velocity") if cfg.channel["velocity"] else -1,
                         self.floors.iacc[-1]]
            self.disp_ref, self.vel_ref, self.acc_ref = displacement_reference(
                ground_acc, dt, p["table.highpass_hz"])
        else:
            self.valve = ServoValve(specs[0], dt)
        self.channel_names = names
        self.interlocks = ActuatorInterlocks(sp, names, specs)
        self.interface = np.zeros(1)
        #: x_meas, dp_meas, a_meas (table), f_meas, v_meas, a_top, then the step's
        #: table acc target, disp target, command, u_d, force target, force command, u_f
        self.sig = np.zeros(13)
        self._cols: list[int] = []
        self._cfg = cfg

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        cols = ["table.target", "table.command", "table.measured", "table.disp_target",
                "table.disp_measured", "table.acc_true", "table.valve_v", "table.stroke",
                "table.velocity", "table.force"] + _storey_columns(self._cfg) + self.daq.columns
        if self.force:
            c = self.channel_names[1]
            cols += [f"{c}.target", f"{c}.command", f"{c}.measured", f"{c}.valve_v",
                     f"{c}.stroke", f"{c}.velocity", f"{c}.force"]
        return cols

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table servo on the (compensated) displacement target; the force loop.

        Parameters
        ----------
        n : int
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``table`` partition: the table's displacement target (m);
            ``force``: the ground acceleration (m/s²) and the force target (N).
        """
        s, sp = self.sig, self.specimen
        if self.force:
            x_t, v_t, a_t = self.disp_ref[n + 1], self.vel_ref[n + 1], self.acc_ref[n + 1]
        else:
            part = self.partition
            x_t, v_t, a_t = targets[0], part.target_vel, part.target_acc
        x_c = x_t if self.table_compensator is None else self.table_compensator.step(t, x_t, s[0])
        u_d = self.servo.step(x_c, v_t, s[0], s[2], s[1])
        s[6], s[7], s[8], s[9] = a_t, x_t, x_c, u_d
        af, ctrl = sp.actuator_force, sp.ctrl
        if self.force:
            f_t = targets[1]
            f_c = f_t if self.force_compensator is None else self.force_compensator.step(t, f_t, s[3])
            if self.shaped:
                u_f = self.force_loop.step(f_c, s[3], u_d, s[1])
            else:
                u_f = self.force_loop.step(f_c, s[3], s[4], s[5])
            s[10], s[11], s[12] = f_t, f_c, u_f
            ctrl[self.i_table] = self.valves[0].flow_rate(u_d, af[self.i_table])
            ctrl[self.i_force] = self.valves[1].flow_rate(u_f, af[self.i_force])
        else:
            ctrl[self.i_table] = self.valve.flow_rate(u_d, af[self.i_table])

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface value of the partition.

        ``table`` with a substructure: the specimen's force on the support,
        −(load cell), N; ``force``: the top floor's absolute acceleration, m/s²;
        a conventional test: 0 (unused).

        Parameters
        ----------
        n : int
        """
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        s, i = self.sig, self._i
        s[0], s[1], s[2] = v[i[0]], v[i[1]], v[i[2]]
        if self.force:
            j = self._i_f
            s[3], s[4], s[5] = v[j[0]], v[j[1]] if j[1] >= 0 else 0.0, v[j[2]]
            self.interface[0] = s[5]
        elif self._i_lc >= 0:
            self.interface[0] = -v[self._i_lc]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of step ``n``.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, s, d, it = self._cols, self.sig, self.specimen.data, self.i_table
        row[c[0]], row[c[1]], row[c[2]] = s[6], s[8], s[2]
        row[c[3]], row[c[4]], row[c[5]] = s[7], s[0], self.sensors.true_values[self._i[2]]
        row[c[6]], row[c[7]], row[c[8]], row[c[9]] = (s[9], d.actuator_length[it],
                                                      d.actuator_velocity[it], d.actuator_force[it])
        self.floors.record(row, c, 10)
        self.daq.record(row, c, 10 + 2 * len(self.floors.qadr))
        if self.force:
            k, jf = 10 + 2 * len(self.floors.qadr) + self.daq.n, self.i_force
            row[c[k]], row[c[k + 1]], row[c[k + 2]], row[c[k + 3]] = s[10], s[11], s[3], s[12]
            row[c[k + 4]], row[c[k + 5]], row[c[k + 6]] = (d.actuator_length[jf],
                                                           d.actuator_velocity[jf],
                                                           d.actuator_force[jf])

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """Stroke, velocity and force capacities of the table (and force actuator).

        Parameters
        ----------
        t : float
        """
        return self.interlocks.check(t)


class IdealLoading(WritesColumns):
    """The ideal loading system (module docstring).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    partition : object
        The run's partition; ``table`` type: its ``interface_acceleration(n)``
        is what the table reproduces.
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s².
    n_steps : int
    """

    def __init__(self, lab, p: ParamSet, partition, ground_acc: np.ndarray, n_steps: int):
        cfg = lab.cfg
        dt, _ = lab.loop_steps(p)
        from .rig import ideal_physics_step     # RK4's step (loop.ideal_physics)
        self.specimen = sp = Specimen(lab.analysis.physical_model(lab, p, ideal=True), dt,
                                      ideal_physics_step(lab, p, dt), integrator="rk4")
        self.sensors = arr = SensorArray(lab.analysis.sensors(lab, p, True), sp, n_steps,
                                         np.random.default_rng(0), ideal=True)
        self.floors = _Floors(cfg, sp, arr)
        self.daq = _Recorded(lab, arr, sp, raw=False)
        self.partition = partition
        self.gravity = sp.model.opt.gravity
        self.ground_acc = ground_acc
        self.force = cfg.channel is not None
        self._i_lc = arr.index("specimen.load_cell") if "specimen.load_cell" in arr.names else -1
        self._i_top = self.floors.iacc[-1] if self.floors.iacc else -1
        if self.force:
            top = sp.model.jnt_bodyid[sp.model.joint(cfg.joints[-1]).id]
            self.xfrc = sp.data.xfrc_applied[top]
            self.disp_ref, _, _ = displacement_reference(ground_acc, dt, p["table.highpass_hz"])
            self.channel = lab.force_channel
        self.interface = np.zeros(1)
        #: mean and end table acceleration (m/s²), disp target (m), previous and current force (N)
        self.sig = np.zeros(5)
        self._cols: list[int] = []
        self._cfg = cfg

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        cols = ["table.target", "table.command", "table.measured", "table.disp_target",
                "table.disp_measured", "table.acc_true"] + _storey_columns(self._cfg) + self.daq.columns
        if self.force:
            c = self.channel
            cols += [f"{c}.target", f"{c}.command", f"{c}.measured"]
        return cols

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Impose the table's mean acceleration over the step (and the mean force).

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        s = self.sig
        if self.force:
            a0, a1 = self.ground_acc[n], self.ground_acc[n + 1]
            s[0], s[1], s[2] = 0.5 * (a0 + a1), a1, self.disp_ref[n + 1]
            s[3], s[4] = s[4], targets[1]
            self.xfrc[0] = 0.5 * (s[3] + s[4])
        else:
            s[0], s[1] = self.partition.interface_acceleration(n)
            s[2] = targets[0]
        self.gravity[0] = -s[0]

    def measure(self, n: int) -> np.ndarray:
        """Exact readings at the end of the step (end acceleration and force imposed).

        Parameters
        ----------
        n : int
        """
        s = self.sig
        self.gravity[0] = -s[1]
        if self.force:
            self.xfrc[0] = s[4]
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        if self.force:
            self.interface[0] = v[self._i_top]
        elif self._i_lc >= 0:
            self.interface[0] = -v[self._i_lc]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target = command = measured: the table did what it was asked.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, s = self._cols, self.sig
        row[c[0]] = row[c[2]] = row[c[5]] = s[1]
        row[c[1]] = row[c[3]] = row[c[4]] = s[2]
        self.floors.record(row, c, 6)
        self.daq.record(row, c, 6 + 2 * len(self.floors.qadr))
        if self.force:
            k = 6 + 2 * len(self.floors.qadr) + self.daq.n
            row[c[k]] = row[c[k + 1]] = row[c[k + 2]] = s[4]

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.ideal_compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .ideal_compiled import block
        return block(self, partition, rows, qpos, watchdogs, delay=False)

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
        """
        return None
