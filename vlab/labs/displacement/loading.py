"""The loading systems of a displacement lab: ideal (prescribed motion) and servo-hydraulic.

Realistic (:class:`ServoLoading`), per channel: the compensator (or one MIMO
controller over all channels) turns the target into a command; a
proportional servo-controller (``kp``, V/m) on the LVDT drives a servo-valve
(:class:`~vlab.loading.hydraulics.ServoValve`) whose flow feeds the file's oil
column; LVDT and load cell are :class:`~vlab.loading.sensors.Sensor`\\ s of one
:class:`~vlab.loading.sensors.SensorArray` (noise and A/D quantisation; the
fault injector and the watchdogs find them there); stroke, velocity and
force interlocks over all channels (:class:`~vlab.loading.interlocks.
ActuatorInterlocks`).

Ideal (:class:`PrescribedLoading`, ``--ideal``): every interface coordinate
follows its target exactly and the forces are MuJoCo's inverse dynamics of
the specimen (``mj_inverse``).

Record columns per channel ``CH``: ``CH.target``, ``CH.command``,
``CH.measured`` (m), ``CH.force_measured`` (N) and, realistic, ``CH.stroke``
(m), ``CH.velocity`` (m/s), ``CH.force`` (N: the oil column's).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from vlab.controllers.mimo import is_mimo
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.params import ParamSet
from vlab.record import WritesColumns

from .interlock import InstabilityMonitor
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.servo import table_servo_step

from .servo import servo_step
from .devices import DeviceChannelSpecimen, DevicePrescribedSpecimen
from .specimen import ChannelSpecimen, PrescribedSpecimen

if TYPE_CHECKING:
    from . import DisplacementLab

__all__ = ["ControllerSet", "PrescribedLoading", "ServoLoading", "ServoRig"]


class ControllerSet:
    """The actuator control of a run: one SISO compensator per channel, or one MIMO controller.

    Parameters
    ----------
    channels : tuple of str
        The lab's channels, in order.
    siso : list, optional
        One compensator per channel (``step(t, target, measured) -> float``).
    mimo : object, optional
        A MIMO controller (``channels``, ``step(t, targets, measured) -> array``),
        its arrays in the order of its own ``channels``.
    """

    def __init__(self, channels: tuple, siso=None, mimo=None):
        self.siso = list(siso) if siso is not None else None
        self.mimo = mimo
        self.channels = tuple(channels)
        self._order = None
        if mimo is not None:
            order = [self.channels.index(c) for c in mimo.channels]
            if order != list(range(len(self.channels))):
                self._order = np.array(order, dtype=np.int64)
            self._t = np.zeros(len(order))
            self._m = np.zeros(len(order))

    def step(self, t: float, targets: np.ndarray, measured: np.ndarray, out: np.ndarray) -> None:
        """Fill ``out`` with the channels' commands (m).

        Parameters
        ----------
        t : float
            Time of the step, s.
        targets, measured : ndarray
            Per channel, m.
        out : ndarray
            The commands, m.
        """
        if self.mimo is not None:
            if self._order is None:
                out[:] = self.mimo.step(t, targets, measured)
            else:
                np.take(targets, self._order, out=self._t)
                np.take(measured, self._order, out=self._m)
                out[self._order] = self.mimo.step(t, self._t, self._m)
            return
        for i, c in enumerate(self.siso):
            out[i] = c.step(t, float(targets[i]), float(measured[i]))

    def names(self) -> dict:
        """``{channel: compensator name}`` (the MIMO controller's name on every channel)."""
        if self.mimo is not None:
            nm = getattr(self.mimo, "name", type(self.mimo).__name__)
            return {ch: nm for ch in self.channels}
        return {ch: getattr(c, "name", type(c).__name__) for ch, c in zip(self.channels, self.siso)}


def controller_set(lab: "DisplacementLab", p: ParamSet, compensator, run=None) -> ControllerSet:
    """The run's :class:`ControllerSet` from what ``assemble`` was given, reset on the plant.

    A MIMO controller is reset with :meth:`DisplacementLab.plant_model`; one
    SISO compensator is copied to every channel; a dict sets the channels it
    names, the others take the lab's default. Each SISO compensator is reset
    with its channel's :class:`~vlab.controllers.base.PlantModel`.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    compensator : object, dict or None
    run : RunPlant, optional
        The set-up the run builds (:meth:`.seed.SeedAnalysis.run_plant`; default nominal).
    """
    import copy

    from vlab.controllers.base import Compensator
    names = tuple(ch.name for ch in lab.channels)
    if is_mimo(compensator) and not isinstance(compensator, Compensator):
        compensator.reset(lab.plant_model(p))
        return ControllerSet(names, mimo=compensator)
    if isinstance(compensator, dict):
        given = dict(compensator)
        comps = [given[nm] if nm in given else lab.default_compensator_factory() for nm in names]
    else:
        one = compensator if compensator is not None else Compensator()
        comps = [one] + [copy.deepcopy(one) for _ in names[1:]]
    for ch, c in zip(lab.channels, comps):
        c.reset(lab.channel_plant(p, ch) if run is None else lab.channel_plant(p, ch, run))
    return ControllerSet(names, siso=comps)


class PrescribedLoading(WritesColumns):
    """Ideal or pure-delay actuators: the commands imposed exactly, the forces by inverse dynamics.

    ``--ideal``: no compensator, no delay, exact sensors. ``actuator.model =
    pure-delay``: the compensators' commands imposed ``delay_s`` late
    (:class:`~.specimen.PrescribedSpecimen`), LVDT and load-cell noise, the
    stroke interlock and the instability monitor.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specimen alone (no oil columns needed).
    dt : float
        Control step, s.
    joints, T : sequence of str, ndarray
        The specimen's joints and ``x = T q`` (:class:`~.specimen.SpecimenAtInterface`).
    channels : tuple of str
    n_steps : int
    controllers : ControllerSet, optional
        On the command path (None: the command is the target).
    delay_s : float
        The actuators' pure delay, s.
    rng : numpy.random.Generator, optional
        Sensor noise (drawn for every step and channel: LVDT, load cell).
    noise_rms : ndarray, shape (n, 2), optional
        Each channel's LVDT (m) and load-cell (N) noise RMS (None: exact sensors).
    strokes : sequence of float, optional
        Each channel's stroke ±, m (None: no limit).
    monitor : InstabilityMonitor, optional
    constants : dict, optional
        Record columns holding one value for the run.
    devices : sequence of DeviceSpec, optional
        The specimen's devices (:mod:`.devices`): their forces added to the interface's.
    design : LawDesign, optional
        For a regulated device law.
    """

    def __init__(self, spec, dt: float, joints, T, channels: tuple, n_steps: int,
                 controllers: ControllerSet | None = None, delay_s: float = 0.0,
                 rng: np.random.Generator | None = None, noise_rms=None, strokes=None,
                 monitor: InstabilityMonitor | None = None, constants: dict | None = None,
                 devices=(), design=None):
        self.channels = tuple(channels)
        n = len(self.channels)
        if devices:
            self.specimen = DevicePrescribedSpecimen(spec, dt, joints, T, n_steps, delay_s, devices,
                                                     design)
            self.devices = self.specimen.devices
        else:
            self.specimen = PrescribedSpecimen(spec, dt, joints, T, n_steps, delay_s)
            self.devices = None
        self.controllers = controllers
        self.monitor = monitor
        self.strokes = None if strokes is None else [float(s) for s in strokes]
        sig = np.zeros((n, 2)) if noise_rms is None else np.asarray(noise_rms, float)
        self._noise = (rng.standard_normal((n_steps + 1, n, 2)) * sig if rng is not None
                       else np.zeros((n_steps + 1, n, 2)))
        if self.devices and rng is not None:
            self.devices.draw_noise(rng, n_steps)       # after the channels' draws
        self.constants = dict(constants or {})
        self.targets = np.zeros(n)
        self.command = np.zeros(n)
        self.x_meas = np.zeros(n)
        self.f_meas = np.zeros(n)
        self.interface = np.zeros(n)

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        out = [f"{ch}.{q}" for ch in self.channels
               for q in ("target", "command", "measured", "force_measured", "stroke", "velocity",
                         "force")]
        if self.monitor is not None:
            out.append("interface.spurious_energy")
        return out + list(self.constants) + (self.devices.columns() if self.devices else [])

    def bind(self, record) -> None:
        """Look up the record's columns (:class:`~vlab.record.WritesColumns`), the devices' too."""
        super().bind(record)
        if self.devices:
            self.devices.bind(self._record_columns[-len(self.devices.columns()):])

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Take the targets and the commands the compensators make of them (m).

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        self.targets[:] = targets
        if self.controllers is None:
            self.command[:] = targets
        else:
            self.controllers.step(t, self.targets, self.x_meas, self.command)
        if self.devices:
            self.devices.command(n, t)
        self.specimen.push(self.command)

    def measure(self, n: int) -> np.ndarray:
        """The forces the specimen took at its interface coordinates (with sensor noise), N.

        Parameters
        ----------
        n : int
        """
        sp, nz = self.specimen, self._noise[n + 1]
        if self.devices:
            self.devices.sense(n)
        for i in range(len(self.channels)):
            self.x_meas[i] = sp.x[i] + nz[i, 0]
            self.f_meas[i] = self.interface[i] = sp.force[i] + nz[i, 1]
        if self.monitor is not None:
            self.monitor.update(self.targets[0], self.x_meas[0], self.f_meas[0])
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and the imposed motions.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, sp = self._cols, self.specimen
        for i in range(len(self.channels)):
            j = 7 * i
            row[c[j]], row[c[j + 1]] = self.targets[i], self.command[i]
            row[c[j + 2]], row[c[j + 3]] = self.x_meas[i], self.f_meas[i]
            row[c[j + 4]], row[c[j + 5]], row[c[j + 6]] = sp.x[i], sp.v[i], sp.force[i]
        j = 7 * len(self.channels)
        if self.monitor is not None:
            row[c[j]] = self.monitor.spurious
            j += 1
        for k, v in enumerate(self.constants.values()):
            row[c[j + k]] = v
        if self.devices:
            self.devices.record(row)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.prescribed_compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .prescribed_compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """The stroke of every channel, then the instability monitor (none for ``--ideal``).

        Parameters
        ----------
        t : float
        """
        if self.strokes is not None:
            for ch, x, s in zip(self.channels, self.specimen.x, self.strokes):
                if abs(x) > s:
                    return (f"actuator '{ch}' stroke limit {s:g} m exceeded at t={t:.3f} s "
                            f"(x={x:.4g} m)")
        return self.monitor.check(t) if self.monitor is not None else None


@dataclass
class ServoRig:
    """What a realistic run's loading system is built from (:meth:`DisplacementLab.servo_rig`).

    Attributes
    ----------
    spec : mujoco.MjSpec
        The physical half, with each channel's LVDT and load cell.
    dt, dtp : float
        Control and physics steps, s.
    integrator : str
        MuJoCo's integrator (:class:`vlab.specimen.Specimen`).
    channels : tuple of str
        The channels, in order.
    actuators : tuple of str
        Each channel's MJCF oil column.
    specs : tuple of HydraulicActuatorSpec
        Each channel's actuator (capacities, interlocks).
    sensors : list of Sensor
        ``CH.lvdt`` and ``CH.load_cell`` of every channel (one SensorArray).
    servos : ndarray, shape (n, 5)
        Each channel's servo row (:data:`.servo.SERVO_ROW`).
    valves : list
        Each channel's valve (its ``kernel`` is what :func:`.servo.servo_step` takes).
    constants : dict
        Record columns holding one value for the whole run (e.g. the specimen as built).
    devices : tuple of DeviceSpec
        The specimen's devices (:mod:`.devices`; none: empty).
    interface : SpecimenAtInterface or None
        With devices: the interface transform (the specimen's joints and ``T``).
    design : LawDesign or None
        With devices: what a regulated law is designed on.
    table_servos : list or None
        Per channel a :class:`~vlab.loading.servo.TableServo` (``actuator.servo =
        "pid-dp"``) or None (the row's servo).
    seed_law : object or None
        A regulated device law of the seed analysis (:meth:`.devices.LabDevices.use_law`).
    n_floors : int
        The floors the seed's law sees.
    device_noise : callable or None
        ``(rng, n_steps) -> ndarray or None``: the seed's device noise (:meth:`.seed.SeedAnalysis.device_noise`).
    interlock : callable or None
        ``(specimen) -> object with check(t) or None``: the seed's interlock.
    """

    spec: object
    dt: float
    dtp: float
    integrator: str
    channels: tuple
    actuators: tuple
    specs: tuple
    sensors: list
    servos: np.ndarray
    valves: list
    constants: dict = field(default_factory=dict)
    devices: tuple = ()
    interface: object = None
    design: object = None
    table_servos: object = None
    seed_law: object = None
    n_floors: int = 0
    device_noise: object = None
    interlock: object = None

    @property
    def records_voltage(self) -> bool:
        """Whether a channel has the benchmark servo (its D/A output is recorded)."""
        return bool(np.any(self.servos[:, 0] != 0.0))


class ServoLoading(WritesColumns):
    """The realistic loading system: servo-controllers, servo-valves, the file's oil columns.

    Parameters
    ----------
    rig : ServoRig
    n_steps : int
    controllers : ControllerSet
        On the command path (targets → commands).
    rng : numpy.random.Generator
        Sensor noise.
    monitor : InstabilityMonitor, optional
        The energy-ratio interlock (:mod:`.interlock`).
    """

    def __init__(self, rig: ServoRig, n_steps: int, controllers: ControllerSet,
                 rng: np.random.Generator, monitor: InstabilityMonitor | None = None):
        self.channels = tuple(rig.channels)
        self.dt = rig.dt
        aliases = dict(zip(rig.channels, rig.actuators))
        if rig.devices:
            self.specimen = DeviceChannelSpecimen(rig.spec, rig.dt, rig.dtp, rig.integrator,
                                                  aliases, rig.devices, rig.interface.joints,
                                                  rig.interface.T, rig.design, rig.seed_law,
                                                  rig.n_floors)
            self.devices = self.specimen.devices
        else:
            self.specimen = ChannelSpecimen(rig.spec, rig.dt, rig.dtp, rig.integrator, aliases)
            self.devices = None
        self.specs = tuple(rig.specs)
        self.valves = list(rig.valves)
        self.servos = np.ascontiguousarray(rig.servos, dtype=float)
        sp = self.specimen
        self.sensors = SensorArray(rig.sensors, sp, n_steps, rng)
        if self.devices:
            noise = rig.device_noise(rng, n_steps) if rig.device_noise is not None else None
            if noise is None:
                self.devices.draw_noise(rng, n_steps)       # after the sensors' draws
            else:
                self.devices.kernel = self.devices.kernel._replace(noise=noise)
        #: per channel the pid-dp servo-controller (None: the row's)
        self.table_servos = list(rig.table_servos) if rig.table_servos else None
        self.extra_interlock = rig.interlock(sp) if rig.interlock is not None else None
        self._il = [self.sensors.index(f"{ch}.lvdt") for ch in self.channels]
        self._ic = [self.sensors.index(f"{ch}.load_cell") for ch in self.channels]
        self._ia = [sp.actuator_index(a) for a in rig.actuators]
        self.controllers = controllers
        self.monitor = monitor
        self.interlocks = ActuatorInterlocks(sp, self.channels, self.specs)
        n = len(self.channels)
        self.interface = np.zeros(n)
        self.targets = np.zeros(n)
        self.command = np.zeros(n)
        self.x_meas = np.zeros(n)
        self.f_meas = np.zeros(n)
        #: each channel's servo-valve command of the last step, V
        self.voltage = np.zeros(n)
        self.records_voltage = rig.records_voltage
        self.constants = dict(rig.constants)
        self._constant_values = np.array(list(self.constants.values()), dtype=float)
        self._ctrl, self._force = sp.ctrl, sp.actuator_force
        d = sp.data
        self._length, self._velocity = d.actuator_length, d.actuator_velocity

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        out = [f"{ch}.{q}" for ch in self.channels
               for q in ("target", "command", "measured", "force_measured", "stroke",
                         "velocity", "force")]
        if self.records_voltage:
            out += [f"{ch}.valve_v" for ch in self.channels]
        if self.monitor is not None:
            out.append("interface.spurious_energy")
        return out + list(self.constants) + (self.devices.columns() if self.devices else [])

    def bind(self, record) -> None:
        """Look up the record's columns (:class:`~vlab.record.WritesColumns`), the devices' too."""
        super().bind(record)
        if self.devices:
            self.devices.bind(self._record_columns[-len(self.devices.columns()):])

    @property
    def voltage_columns(self) -> np.ndarray:
        """The record columns of the valve commands (none when not recorded)."""
        n = len(self.channels)
        return self._record_columns[7 * n:8 * n] if self.records_voltage else \
            np.zeros(0, dtype=np.int64)

    @property
    def tail_columns(self) -> tuple[int, np.ndarray]:
        """The spurious-energy column (−1: none) and the constants' columns."""
        j = 7 * len(self.channels) + (len(self.channels) if self.records_voltage else 0)
        c, nc = self._record_columns, len(self.constants)
        if self.monitor is not None:
            return int(c[j]), c[j + 1:j + 1 + nc]
        return -1, c[j:j + nc]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the targets, run the servo-controllers and the valves.

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        self.targets[:] = targets
        self.controllers.step(t, self.targets, self.x_meas, self.command)
        ctrl, force, cmd, xm = self._ctrl, self._force, self.command, self.x_meas
        ts = self.table_servos
        for i, ia in enumerate(self._ia):
            if ts is not None and ts[i] is not None:
                u = table_servo_step(ts[i].kernel, float(cmd[i]), 0.0, float(xm[i]),
                                     float(self.f_meas[i]))
                self.voltage[i], ctrl[ia] = u, servo_valve_flow(self.valves[i].kernel, u,
                                                                float(force[ia]))
                continue
            self.voltage[i], ctrl[ia] = servo_step(self.servos[i], self.valves[i].kernel,
                                                   float(cmd[i]), float(xm[i]), float(force[ia]))
        if self.devices:
            self.devices.command(n, t)

    def measure(self, n: int) -> np.ndarray:
        """LVDTs and load cells with noise and quantisation; return the forces, N.

        Parameters
        ----------
        n : int
        """
        self.specimen.sense()
        if self.devices:
            self.devices.sense(n)
        v = self.sensors.read(n + 1)
        for i in range(len(self._il)):
            self.x_meas[i] = v[self._il[i]]
            self.f_meas[i] = self.interface[i] = v[self._ic[i]]
        if self.monitor is not None:
            self.monitor.update(self.targets[0], self.x_meas[0], self.f_meas[0])
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and the actuators' states.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c = self._cols
        for i, ia in enumerate(self._ia):
            j = 7 * i
            row[c[j]], row[c[j + 1]] = self.targets[i], self.command[i]
            row[c[j + 2]], row[c[j + 3]] = self.x_meas[i], self.f_meas[i]
            row[c[j + 4]], row[c[j + 5]] = self._length[ia], self._velocity[ia]
            row[c[j + 6]] = self._force[ia]
        for j, u in zip(self.voltage_columns, self.voltage):
            row[j] = u
        je, jc = self.tail_columns
        if je >= 0:
            row[je] = self.monitor.spurious
        for j, v in zip(jc, self._constant_values):
            row[j] = v
        if self.devices:
            self.devices.record(row)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """Stroke, velocity and force interlocks, the seed's interlock, the instability monitor.

        Parameters
        ----------
        t : float
        """
        return (self.interlocks.check(t)
                or (self.extra_interlock.check(t) if self.extra_interlock is not None else None)
                or (self.monitor.check(t) if self.monitor is not None else None))
