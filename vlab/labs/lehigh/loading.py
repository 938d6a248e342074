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
        self.acc = np.zeros(lab.case.n_floors)

    def command(self, acc_abs: np.ndarray) -> None:
        """Run the law on the last measurements; hold the commands on the drivers."""
        self.law.step(acc_abs, self.control_force, self.current_meas, self.volts)
        for j, d in enumerate(self.specimen.dampers):
            d.set_command(self.volts[j])

    def measure(self, n: int) -> None:
        """Damper load cells and current monitors at the end of step ``n``."""
        sp = self.specimen
        for j, d in enumerate(sp.dampers):
            self.force_meas[j] = sp.damper_force[j] + self.noise_f[n + 1, j]
            self.control_force[j] = -self.force_meas[j]
            self.current_meas[j] = d.current + self.noise_i[n + 1, j]

    def columns(self) -> list[str]:
        cols = []
        for j in range(1, len(self.volts) + 1):
            cols += [f"damper{j}.force", f"damper{j}.desired", f"damper{j}.command_v",
                     f"damper{j}.current", f"damper{j}.stroke", f"damper{j}.velocity"]
        return cols

    def values(self):
        sp = self.specimen
        des = self.law.desired
        for j, d in enumerate(sp.dampers):
            yield self.force_meas[j]
            yield (-des[j]) if des is not None else 0.0
            yield self.volts[j]
            yield d.current
            yield sp.damper_stroke[j]
            yield sp.damper_velocity[j]


def _servo_loops(lab: LehighLab, p: ParamSet, dt: float):
    """The three actuators' specs, valves and inner servo-loops (P + differential pressure)."""
    specs = lab.actuator_specs(p)
    settings = TableServoSettings(kp=p["servo.kp"], dp_gain=p["servo.dp_gain"],
                                  dp_highpass_hz=p["servo.dp_highpass_hz"])
    return (specs, [ServoValve(s, dt) for s in specs],
            [TableServo(settings, s, dt) for s in specs])


class DBFLoading:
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
        self.lab = lab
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
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns of this loading system."""
        cols = []
        for a in ACTUATORS:
            cols += [f"{a}.target", f"{a}.command", f"{a}.measured", f"{a}.load_cell", f"{a}.valve_v",
                     f"{a}.stroke", f"{a}.velocity", f"{a}.force"]
        return cols + self.dampers.columns()

    def bind(self, record) -> None:
        """Look up the record's column indices once."""
        self._cols = [record.col(c) for c in self.columns()]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Damper law, actuator control, servo-loops, valves."""
        np.add(self.integ.a[: self.n_floors], self.ground[n], out=self.acc)
        self.dampers.command(self.acc)
        self.targets[:] = targets
        self.controller.step(t, targets, self.x_meas, self.u_cmd)
        ctrl, af = self.specimen.ctrl, self.specimen.actuator_force
        for i in range(3):
            v = self.servos[i].step(self.u_cmd[i], 0.0, self.x_meas[i], self.f_meas[i])
            self.volts[i] = v
            ctrl[self.i_act[i]] = self.valves[i].flow_rate(v, af[self.i_act[i]])

    def measure(self, n: int) -> np.ndarray:
        """LVDTs, load cells (the interface forces) and damper channels."""
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        for i in range(3):
            self.x_meas[i] = v[self.i_lvdt[i]]
            self.f_meas[i] = v[self.i_lc[i]]
        self.dampers.measure(n)
        self.interface[:] = self.f_meas
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements, actuator states, damper channels."""
        d = self.specimen.data
        c = self._cols
        j = 0
        for i in range(3):
            a = self.i_act[i]
            for val in (self.targets[i], self.u_cmd[i], self.x_meas[i], self.f_meas[i], self.volts[i],
                        d.actuator_length[a], d.actuator_velocity[a], d.actuator_force[a]):
                row[c[j]] = val
                j += 1
        for val in self.dampers.values():
            row[c[j]] = val
            j += 1

    def check(self, t: float):
        """Actuator stroke, velocity and force capacities; the frame's drift limit."""
        return self.interlocks.check(t) or self.drift_interlock.check(t)


class IdealDBFLoading:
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
        self._x0 = np.zeros(3)
        self._v0 = np.zeros(3)
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns of this loading system."""
        cols = []
        for a in ACTUATORS:
            cols += [f"{a}.target", f"{a}.command", f"{a}.measured", f"{a}.load_cell"]
        return cols + self.dampers.columns()

    def bind(self, record) -> None:
        """Look up the record's column indices once."""
        self._cols = [record.col(c) for c in self.columns()]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Damper law; the path of the floors from the committed to the predicted state."""
        integ = self.integ
        np.add(integ.a[: self.n_floors], self.ground[n], out=self.acc)
        self.dampers.command(self.acc)
        self.targets[:] = targets
        self._x0[:] = integ.x[:3]
        self._v0[:] = integ.v[:3]
        self.specimen.set_path(self._x0, self._v0, targets, integ.v_pred[:3])

    def measure(self, n: int) -> np.ndarray:
        """Exact forces holding the floors: −(passive + damper) generalised forces on them."""
        sp = self.specimen
        sp.sense()
        self.sensors.read(n + 1)
        d = sp.data
        for i, dof in enumerate(self.floors):
            self.interface[i] = -(d.qfrc_passive[dof] + d.qfrc_applied[dof])
        self.dampers.measure(n)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets = commands = measurements; damper channels."""
        c = self._cols
        j = 0
        q = self.specimen.data.qpos
        for i in range(3):
            for val in (self.targets[i], self.targets[i], q[self.floors[i]], self.interface[i]):
                row[c[j]] = val
                j += 1
        for val in self.dampers.values():
            row[c[j]] = val
            j += 1

    def check(self, t: float):
        """No limits."""
        return None
