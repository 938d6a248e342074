"""The loading system of the Lehigh labs.

Three actuators on the reaction wall and the dampers' command channels.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks, StoreyDriftInterlock
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.params import ParamSet
from vlab.record import WritesColumns

from .kernels import (damper_channels_hold, damper_channels_measure, damper_channels_record,
                      dbf_drive_servos,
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


class PureDelayDBFLoading(WritesColumns):
    """Three ideal actuators that impose their commands exactly, a pure delay τ late.

    ``actuator.model = pure-delay``: each DBF floor follows its target of
    ``t − τ`` — the computed interface state (displacement, velocity,
    acceleration) of that time, interpolated between steps (cubic Hermite
    in displacement and velocity, linear in acceleration; rest before 0) —
    along a cubic Hermite path over the step; the bracing DOFs and the MR
    dampers respond dynamically. The load cells read the specimen's force
    on each floor: the floor's inertia (its mass times the imposed
    acceleration), the frame's and the bracing's restoring and damping
    forces and the damper's reaction, exactly (no sensor noise). The
    partition does not carry the DBF floors' mass (as with the
    servo-hydraulic actuators). What :func:`.planning.stability` assumes, to
    find the critical delay on the full simulation.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    ground : ndarray
        The applied ground acceleration, m/s².
    partition : MultiActuatorPartition
    law
        The damper command law.
    n_steps : int
    delay_s : float
        τ, s (≥ 0).
    """

    def __init__(self, lab: LehighLab, p: ParamSet, ground: np.ndarray, partition, law,
                 n_steps: int, delay_s: float):
        self.lab = lab
        self.dt = lab.loop_steps(p)[0]
        self.specimen = _make_specimen(lab, p, ideal=True)
        self.sensors = SensorArray(lab.sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.dampers = _DamperChannels(lab, p, self.specimen, law, n_steps,
                                       np.random.default_rng(0), ideal=True)
        self.drift_interlock = StoreyDriftInterlock(
            self.specimen, [f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)], p["limits.drift"])
        self.integ = partition.integrator
        self.iface = np.asarray(partition.iface, dtype=np.int64)
        self.ground = ground
        self.n_floors = lab.case.n_floors
        self.floors = np.asarray(self.specimen.floor_dofs, dtype=np.int64)
        m = lab.specimen_matrices(p)[0]
        self.floor_mass = np.array([m[i, i] for i in range(N_DBF_FLOORS)])
        self.delay_steps = float(delay_s) / self.dt
        #: committed interface state of every step (x, v, a), row n at t = n·Δt; row n + 1 holds
        #: the prediction (x_pred, v_pred, a_n) until the step is committed
        self.hist = np.zeros((n_steps + 2, 3, N_DBF_FLOORS))
        self.acc = np.zeros(self.n_floors)
        self.targets = np.zeros(N_DBF_FLOORS)
        self.x_d = np.zeros(N_DBF_FLOORS)
        self.v_d = np.zeros(N_DBF_FLOORS)
        self.a_d = np.zeros(N_DBF_FLOORS)
        self.interface = np.zeros(N_DBF_FLOORS)
        self.kernel = (self.acc, self.integ.a, ground, self.dampers.kernel)

    def columns(self) -> list[str]:
        """Record columns of this loading system."""
        cols = []
        for a in ACTUATORS:
            cols += [f"{a}.target", f"{a}.command", f"{a}.measured", f"{a}.load_cell",
                     f"{a}.stroke", f"{a}.velocity", f"{a}.force"]
        return cols + self.dampers.columns()

    def _delayed(self, j: float) -> None:
        """``x_d``, ``v_d``, ``a_d``: the interface state at fractional step ``j``."""
        x, v, a = self.x_d, self.v_d, self.a_d
        if j <= 0.0:
            for i in range(N_DBF_FLOORS):
                x[i] = v[i] = a[i] = 0.0
            return
        n0 = int(math.floor(j))
        w = j - n0
        h0, h1 = self.hist[n0], self.hist[min(n0 + 1, len(self.hist) - 1)]
        dt = self.dt
        w2, w3 = w * w, w * w * w
        c0, c1, c2, c3 = 2 * w3 - 3 * w2 + 1, (w3 - 2 * w2 + w) * dt, -2 * w3 + 3 * w2, (w3 - w2) * dt
        d0, d1, d3 = (6 * w2 - 6 * w) / dt, 3 * w2 - 4 * w + 1, 3 * w2 - 2 * w
        for i in range(N_DBF_FLOORS):
            x[i] = c0 * h0[0, i] + c1 * h0[1, i] + c2 * h1[0, i] + c3 * h1[1, i]
            v[i] = d0 * (h0[0, i] - h1[0, i]) + d1 * h0[1, i] + d3 * h1[1, i]
            a[i] = (1.0 - w) * h0[2, i] + w * h1[2, i]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Damper law; the floors' path from their state to the interface state of ``t − τ``."""
        dbf_floor_accelerations(self.kernel, n)
        self.dampers.command(self.acc)
        integ, now, nxt = self.integ, self.hist[n], self.hist[n + 1]
        q, qv, path = self.specimen.data.qpos, self.specimen.data.qvel, self.specimen.path
        for i in range(N_DBF_FLOORS):
            k = self.iface[i]
            self.targets[i] = targets[i]
            now[0, i], now[1, i], now[2, i] = integ.x[k], integ.v[k], integ.a[k]
            nxt[0, i], nxt[1, i], nxt[2, i] = integ.x_pred[k], integ.v_pred[k], integ.a[k]
            path[0, i], path[1, i] = q[self.floors[i]], qv[self.floors[i]]
        self._delayed(n + 1 - self.delay_steps)
        path[2], path[3] = self.x_d, self.v_d

    def measure(self, n: int) -> np.ndarray:
        """The specimen's force on each floor: inertia + passive + damper reactions."""
        self.specimen.sense()
        self.sensors.read(n + 1)
        d = self.specimen.data
        for i, dof in enumerate(self.floors):
            self.interface[i] = self.floor_mass[i] * self.a_d[i] - (d.qfrc_passive[dof]
                                                                   + d.qfrc_applied[dof])
        self.dampers.measure(n)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets as proposed, commands and positions as imposed (delayed), load cells;
        the kinematic actuators' stroke, velocity and force (magnitudes)."""
        c = self._record_columns
        q = self.specimen.data.qpos
        for i in range(N_DBF_FLOORS):
            j = 7 * i
            row[c[j]] = self.targets[i]
            row[c[j + 1]] = self.x_d[i]
            row[c[j + 2]] = q[self.floors[i]]
            row[c[j + 3]] = self.interface[i]
            row[c[j + 4]] = abs(self.x_d[i])
            row[c[j + 5]] = abs(self.v_d[i])
            row[c[j + 6]] = abs(self.interface[i])
        damper_channels_record(self.dampers.kernel, c, 7 * N_DBF_FLOORS, row)

    def check(self, t: float):
        """The frame's drift limit (the actuators have none)."""
        return self.drift_interlock.check(t)
