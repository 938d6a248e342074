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

from typing import TYPE_CHECKING

import numpy as np

from vlab import mjcf
from vlab.controllers.mimo import is_mimo
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.params import ParamSet
from vlab.record import WritesColumns

from .schema import channel_value
from .specimen import ChannelSpecimen, PrescribedSpecimen, integrator_name

if TYPE_CHECKING:
    from . import DisplacementLab

__all__ = ["ControllerSet", "PrescribedLoading", "ServoLoading"]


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


def controller_set(lab: "DisplacementLab", p: ParamSet, compensator) -> ControllerSet:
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
        c.reset(lab.channel_plant(p, ch))
    return ControllerSet(names, siso=comps)


class PrescribedLoading(WritesColumns):
    """The ideal loading system: the targets exactly, the forces by inverse dynamics.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    dt : float
        Control step, s.
    n_steps : int
    """

    def __init__(self, lab: "DisplacementLab", p: ParamSet, dt: float, n_steps: int):
        model = lab.interface_model(p)
        self.channels = tuple(ch.name for ch in lab.channels)
        self.specimen = PrescribedSpecimen(lab.build_physical(p, ideal=True), dt, model.joints,
                                           model.T)
        self.interface = self.specimen.force

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return [f"{ch}.{q}" for ch in self.channels
                for q in ("target", "command", "measured", "force_measured")]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Take the target displacements (m).

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        h = self.specimen.history
        h[0] = h[1]
        h[1] = h[2]
        h[2] = targets

    def measure(self, n: int) -> np.ndarray:
        """The forces the specimen took at its interface coordinates, N.

        Parameters
        ----------
        n : int
        """
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target, command and measured displacement are equal.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, x, f = self._cols, self.specimen.history[2], self.interface
        for i in range(x.size):
            j = 4 * i
            row[c[j]] = row[c[j + 1]] = row[c[j + 2]] = x[i]
            row[c[j + 3]] = f[i]

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
        """
        return None


class ServoLoading(WritesColumns):
    """The realistic loading system: P servo-controllers, servo-valves, the file's oil columns.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    dt, dtp : float
        Control and physics steps, s.
    n_steps : int
    controllers : ControllerSet
        On the command path (targets → commands).
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, lab: "DisplacementLab", p: ParamSet, dt: float, dtp: float,
                 n_steps: int, controllers: ControllerSet, rng: np.random.Generator):
        spec = lab.build_physical(p)
        if not p["loop.dt_physics_s"]:
            mjcf.check_option(spec, dtp, integrator_name(spec), str(lab.specimen_path))
        chans = lab.channels
        self.channels = tuple(ch.name for ch in chans)
        self.specimen = ChannelSpecimen(spec, dt, dtp, integrator_name(spec),
                                        {ch.name: ch.actuator for ch in chans})
        self.specs = lab.actuator_specs(p)
        self.valves = [ServoValve(s, dt) for s in self.specs]
        sp = self.specimen
        self.sensors = SensorArray(lab.sensors(p, ideal=False), sp, n_steps, rng)
        self._il = [self.sensors.index(f"{ch}.lvdt") for ch in self.channels]
        self._ic = [self.sensors.index(f"{ch}.load_cell") for ch in self.channels]
        self._ia = [sp.actuator_index(ch.actuator) for ch in chans]
        self.kp = [float(channel_value(p, ch, "kp")) for ch in chans]
        self.controllers = controllers
        self.interlocks = ActuatorInterlocks(sp, self.channels, self.specs)
        n = len(chans)
        self.interface = np.zeros(n)
        self.targets = np.zeros(n)
        self.command = np.zeros(n)
        self.x_meas = np.zeros(n)
        self.f_meas = np.zeros(n)
        self._ctrl, self._force = sp.ctrl, sp.actuator_force
        d = sp.data
        self._length, self._velocity = d.actuator_length, d.actuator_velocity

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return [f"{ch}.{q}" for ch in self.channels
                for q in ("target", "command", "measured", "force_measured", "stroke",
                          "velocity", "force")]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the targets, run the P servo-controllers and the valves.

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        self.targets[:] = targets
        self.controllers.step(t, self.targets, self.x_meas, self.command)
        ctrl, force, cmd, xm = self._ctrl, self._force, self.command, self.x_meas
        for i, ia in enumerate(self._ia):
            u = self.kp[i] * (float(cmd[i]) - float(xm[i]))
            ctrl[ia] = self.valves[i].flow_rate(u, force[ia])

    def measure(self, n: int) -> np.ndarray:
        """LVDTs and load cells with noise and quantisation; return the forces, N.

        Parameters
        ----------
        n : int
        """
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        for i in range(len(self._il)):
            self.x_meas[i] = v[self._il[i]]
            self.f_meas[i] = self.interface[i] = v[self._ic[i]]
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

    def check(self, t: float):
        """Stroke, velocity and force interlocks.

        Parameters
        ----------
        t : float
        """
        return self.interlocks.check(t)
