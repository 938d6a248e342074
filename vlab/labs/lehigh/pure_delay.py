"""Lehigh's pure-delay actuators (``actuator.model = pure-delay``), the seed's own loading.

The displacement kind's pure-delay loading does not carry devices on undriven
joints nor the seed's damper law; :meth:`~.seed_analysis.LehighAnalysis.pure_delay_loading`
supplies this one instead (what :func:`.planning.stability` is checked against: the critical
delay found on the full simulation). Plain Python steps with the kernels below.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vlab.devices.mr_damper import CURRENT, damper_set_command
from vlab.jit import njit
from vlab.loading.interlocks import StoreyDriftInterlock
from vlab.loading.sensors import SensorArray
from vlab.params import ParamSet
from vlab.record import WritesColumns

from .parameters import ACTUATORS, N_DBF_FLOORS
from .specimen import DamperSpecimen, _make_specimen

if TYPE_CHECKING:
    from .lab import LehighLab


@njit
def damper_channels_hold(dampers) -> None:
    """Hold the law's commands (``volts``) on the dampers' current drivers.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    """
    states, consts, volts = dampers[1], dampers[2], dampers[6]
    for j in range(volts.size):
        damper_set_command(states[j], consts[j], volts[j])


@njit
def damper_channels_measure(dampers, n: int) -> None:
    """Damper load cells and current monitors at the end of step ``n``.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    n : int
        The step.
    """
    (_law, states, _consts, force_meas, control_force, current_meas, _volts, noise_f, noise_i,
     damper_force) = dampers[:10]
    for j in range(force_meas.size):
        force_meas[j] = damper_force[j] + noise_f[n + 1, j]
        control_force[j] = -force_meas[j]
        current_meas[j] = states[j, CURRENT] + noise_i[n + 1, j]


@njit
def damper_channels_record(dampers, cols, j: int, row) -> int:
    """The damper channels into ``row`` from column ``cols[j]`` on; the next ``j``.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    cols : ndarray of int
        Record columns.
    j : int
        Index in ``cols`` of the first damper column.
    row : ndarray
        The record row.
    """
    law, states, _consts, force_meas, _cf, _cm, volts = dampers[:7]
    stroke, velocity = dampers[10], dampers[11]
    passive = law[0] == 0
    desired = law[3][12]
    for k in range(volts.size):
        row[cols[j]] = force_meas[k]
        row[cols[j + 1]] = 0.0 if passive else -desired[k]
        row[cols[j + 2]] = volts[k]
        row[cols[j + 3]] = states[k, CURRENT]
        row[cols[j + 4]] = stroke[k]
        row[cols[j + 5]] = velocity[k]
        j += 6
    return j


@njit
def dbf_floor_accelerations(loading, n: int) -> None:
    """The computed absolute floor accelerations the damper law sees at step ``n`` (``acc``).

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel`` or ``IdealDBFLoading.kernel`` (the same first four entries).
    n : int
        The step.
    """
    acc, a, ground = loading[0], loading[1], loading[2]
    ug = ground[n]
    for i in range(acc.size):
        acc[i] = a[i] + ug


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
