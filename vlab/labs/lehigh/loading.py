"""The loading system of the Lehigh labs.

Three actuators on the reaction wall and the dampers' command channels.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks, StoreyDriftInterlock
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.params import ParamSet
from vlab.record import WritesColumns

from .kernels import (damper_channels_hold, damper_channels_measure, dbf_drive_servos,
                      dbf_floor_accelerations, dbf_measure, dbf_record, ideal_measure, ideal_path,
                      ideal_record)
from .parameters import ACTUATORS, N_DBF_FLOORS
from .specimen import DamperSpecimen, _make_specimen

if TYPE_CHECKING:
    from .lab import LehighLab


class _DamperChannels:
    """Damper measurements (force, current) with noise drawn up front, and the command law."""

    def __init__(self, lab: LehighLab, p: ParamSet, specimen: DamperSpecimen, law, n_steps: int,
                 rng: np.random.Generator, ideal: bool):
        nd = lab.n_dampers
        self.specimen = specimen
        self.law = law
        law.reset()
        sig_f = 0.0 if ideal else p["sensors.damper_force_noise"]
        sig_i = 0.0 if ideal else 0.01
        self.noise_f = rng.standard_normal((n_steps + 2, nd)) * sig_f
        self.noise_i = rng.standard_normal((n_steps + 2, nd)) * sig_i
        self.force_meas = np.zeros(nd)       # damper force F_d (load cell), N
        self.control_force = np.zeros(nd)    # force on the structure, −F_d
        self.current_meas = np.zeros(nd)
        self.volts = np.zeros(nd)
        #: what the kernels of :mod:`.kernels` take (``damper_channels_*``)
        self.kernel = (law.kernel, specimen._states, specimen._consts, self.force_meas,
                       self.control_force, self.current_meas, self.volts, self.noise_f,
                       self.noise_i, specimen.damper_force, specimen.damper_stroke,
                       specimen.damper_velocity)

    def command(self, acc_abs: np.ndarray) -> None:
        """Run the law on the last measurements; hold the commands on the drivers."""
        self.law.step(acc_abs, self.control_force, self.current_meas, self.volts)
        damper_channels_hold(self.kernel)

    def measure(self, n: int) -> None:
        """Damper load cells and current monitors at the end of step ``n``."""
        damper_channels_measure(self.kernel, n)

    def columns(self) -> list[str]:
        cols = []
        for j in range(1, len(self.volts) + 1):
            cols += [f"damper{j}.force", f"damper{j}.desired", f"damper{j}.command_v",
                     f"damper{j}.current", f"damper{j}.stroke", f"damper{j}.velocity"]
        return cols


def _servo_loops(lab: LehighLab, p: ParamSet, dt: float):
    """The three actuators' specs, valves and inner servo-loops (P + differential pressure)."""
    specs = lab.actuator_specs(p)
    settings = TableServoSettings(kp=p["servo.kp"], dp_gain=p["servo.dp_gain"],
                                  dp_highpass_hz=p["servo.dp_highpass_hz"])
    return (specs, [ServoValve(s, dt) for s in specs],
            [TableServo(settings, s, dt) for s in specs])


class DBFLoading(WritesColumns):
    """Three servo-hydraulic actuators on the DBF, their control, and the dampers.

    Per step: the damper law runs on the computed absolute floor
    accelerations (the computational side's, as in the seed) and the measured
    damper forces; the actuator controller turns the three displacement
    targets into commands; each inner servo-loop (P + differential-pressure
    stabilisation) drives its valve; the physics advances; LVDTs, load cells
    and damper channels are read.
    """

    def __init__(self, lab: LehighLab, p: ParamSet, ground: np.ndarray, partition, law,
                 controller, n_steps: int, rng: np.random.Generator):
        dt, dtp = lab.loop_steps(p)
        self.lab, self.dt = lab, dt
        self.specimen = _make_specimen(lab, p, ideal=False)
        self.sensors = SensorArray(lab.sensors(p, False), self.specimen, n_steps, rng)
        self.i_lvdt = [self.sensors.index(f"act{i}.lvdt") for i in range(1, 4)]
        self.i_lc = [self.sensors.index(f"act{i}.load_cell") for i in range(1, 4)]
        self.specs, self.valves, self.servos = _servo_loops(lab, p, dt)
        self.i_act = [self.specimen.actuator_index(a) for a in ACTUATORS]
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, self.specs)
        self.drift_interlock = StoreyDriftInterlock(
            self.specimen, [f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)], p["limits.drift"])
        self.controller = controller
        self.dampers = _DamperChannels(lab, p, self.specimen, law, n_steps, rng, ideal=False)
        self.integ = partition.integrator
        self.ground = ground
        self.n_floors = lab.case.n_floors
        self.x_meas = np.zeros(3)
        self.f_meas = np.zeros(3)
        self.u_cmd = np.zeros(3)
        self.volts = np.zeros(3)
        self.targets = np.zeros(3)
        self.interface = np.zeros(3)
        self.acc = np.zeros(self.n_floors)
        sp, d = self.specimen, self.specimen.data
        #: what the ``dbf_*`` kernels of :mod:`.kernels` take
        self.kernel = (self.acc, self.integ.a, ground, self.dampers.kernel, self.targets, self.x_meas,
                       self.f_meas, self.u_cmd, self.volts, tuple(s.kernel for s in self.servos),
                       tuple(v.kernel for v in self.valves), np.array(self.i_act, dtype=np.int64),
                       sp.ctrl, sp.actuator_force, self.sensors.kernel,
                       np.array(self.i_lvdt, dtype=np.int64), np.array(self.i_lc, dtype=np.int64),
                       self.interface, d.actuator_length, d.actuator_velocity)

    def columns(self) -> list[str]:
        """Record columns of this loading system."""
        cols = []
        for a in ACTUATORS:
            cols += [f"{a}.target", f"{a}.command", f"{a}.measured", f"{a}.load_cell", f"{a}.valve_v",
                     f"{a}.stroke", f"{a}.velocity", f"{a}.force"]
        return cols + self.dampers.columns()

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Damper law, actuator control, servo-loops, valves."""
        dbf_floor_accelerations(self.kernel, n)
        self.dampers.command(self.acc)
        self.targets[:] = targets
        self.controller.step(t, targets, self.x_meas, self.u_cmd)
        dbf_drive_servos(self.kernel)

    def measure(self, n: int) -> np.ndarray:
        """LVDTs, load cells (the interface forces) and damper channels."""
        self.specimen.sense()
        dbf_measure(self.kernel, self.sensors.read(n + 1), n)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements, actuator states, damper channels."""
        dbf_record(self.kernel, self._record_columns, row)

    def check(self, t: float):
        """Actuator stroke, velocity and force capacities; the frame's drift limit."""
        return self.interlocks.check(t) or self.drift_interlock.check(t)

    def compiled_steps(self, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
        """Steps in compiled blocks (:func:`.compiled.block`), or None for this configuration.

        Parameters
        ----------
        partition : MultiActuatorPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)


class IdealDBFLoading(WritesColumns):
    """The ideal loading system: the DBF floors follow the targets exactly.

    The floors are driven kinematically along a cubic Hermite path through the
    computed displacements and velocities; the bracing DOFs and the dampers
    respond dynamically; the "load cells" read exactly the force that holds
    each floor on its path without accelerating it (restoring, damping and
    damper forces), so the partition carries the DBF floors' inertia.
    """

    def __init__(self, lab: LehighLab, p: ParamSet, ground: np.ndarray, partition, law,
                 n_steps: int):
        self.lab = lab
        self.specimen = _make_specimen(lab, p, ideal=True)
        self.sensors = SensorArray(lab.sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.dampers = _DamperChannels(lab, p, self.specimen, law, n_steps,
                                       np.random.default_rng(0), ideal=True)
        self.integ = partition.integrator
        self.ground = ground
        self.n_floors = lab.case.n_floors
        self.floors = self.specimen.floor_dofs
        self.acc = np.zeros(self.n_floors)
        self.targets = np.zeros(3)
        self.interface = np.zeros(3)
        integ, d = self.integ, self.specimen.data
        #: what the ``ideal_*`` kernels of :mod:`.kernels` take
        self.kernel = (self.acc, integ.a, ground, self.dampers.kernel, self.targets, integ.x, integ.v,
                       integ.v_pred, self.specimen.path, self.sensors.kernel,
                       np.array(self.floors, dtype=np.int64), d.qfrc_passive, d.qfrc_applied,
                       self.interface, d.qpos)

    def columns(self) -> list[str]:
        """Record columns of this loading system."""
        cols = []
        for a in ACTUATORS:
            cols += [f"{a}.target", f"{a}.command", f"{a}.measured", f"{a}.load_cell"]
        return cols + self.dampers.columns()

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Damper law; the path of the floors from the committed to the predicted state."""
        dbf_floor_accelerations(self.kernel, n)
        self.dampers.command(self.acc)
        ideal_path(self.kernel, targets)

    def measure(self, n: int) -> np.ndarray:
        """Exact forces holding the floors: −(passive + damper) generalised forces on them."""
        self.specimen.sense()
        self.sensors.read(n + 1)
        ideal_measure(self.kernel, n)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets = commands = measurements; damper channels."""
        ideal_record(self.kernel, self._record_columns, row)

    def check(self, t: float):
        """No limits."""
        return None

    def compiled_steps(self, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
        """Steps in compiled blocks (:func:`.compiled.ideal_block`), or None for this configuration.

        Parameters
        ----------
        partition : MultiActuatorPartition
        rows : ndarray
            The record's data.
        qpos : ndarray
            The loop's joint-position history.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import ideal_block
        return ideal_block(self, partition, rows, qpos, watchdogs)
