"""The loading system of jhu-4story.

The shake table and the force actuator (drive, measure, record, check), and the
interaction step test.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vlab.loading.delay import delayed
from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.force_control import DecouplingController, ForceControlDesign
from vlab.controllers.linear import DigitalFilter
from vlab.loading.hydraulics import ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import SensorArray
from vlab.loading.table import displacement_reference
from vlab.loading.tvc import TableController
from vlab.params import ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

from .kernels import drive_valves, record_row, take_measurements

from .parameters import ACTUATORS, PARAMS, actuator_specs, loop_steps
from .specimen import build_physical, physical_storey, sensors, table_servo_settings
from .commissioning import design, table_control


class TableForceLoading(WritesColumns):
    """The realistic loading system: table under PID or TVC, force actuator under C_f + C_D.

    ``table.target`` is the acceleration of the table's displacement reference
    (the motion high-passed at ``table.highpass_hz``: what the table is asked
    to follow, as in the shake-table kind); the target motion itself is the
    report's ``table_fidelity.vs_target_motion``.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s² (n_steps + 1 samples).
    compensator : Compensator
        On the force channel's command path (target force → force reference).
    design : ForceControlDesign
    table_compensator : Compensator or None
        On the table's command path (displacement reference → command), if any.
    n_steps : int
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, p: ParamSet, ground_acc: np.ndarray, compensator: Compensator,
                 design: ForceControlDesign, n_steps: int, rng: np.random.Generator,
                 table_compensator: Compensator | None = None):
        dt, dtp = loop_steps(p)
        self.dt = dt
        self.specimen = Specimen(build_physical(p, ideal=False), dt, dtp)
        self.table_spec, self.force_spec = actuator_specs(p)
        self.valves = (ServoValve(self.table_spec, dt), ServoValve(self.force_spec, dt))
        self.sensors = SensorArray(sensors(p, False), self.specimen, n_steps, rng)
        s = self.sensors
        self._i_floor_acc, self._i_floor_lvdt = s.index("floor1.acc"), s.index("floor1.lvdt")
        self._i_table_lvdt, self._i_table_acc = s.index("table.lvdt"), s.index("table.acc")
        self._i_force = s.index("force.load_cell")
        self.ground_acc = ground_acc
        self.disp_ref, self.vel_ref, self.acc_ref = displacement_reference(
            ground_acc, dt, p["table.highpass_hz"])
        tvc, self.table_control = table_control(p)
        self.servo = TableController(p["table.control"], table_servo_settings(p), tvc,
                                     self.table_spec, dt)
        self._i_dp = s.index("table.dp_force")
        self.cf = DigitalFilter.from_tf(design.cf, dt)
        self.cd = (DecouplingController(design.decoupling, self.table_spec, dt)
                   if p["force.decoupling"] else None)
        self.compensator = compensator
        self.table_compensator = table_compensator
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, (self.table_spec, self.force_spec))
        self.i_table = self.specimen.actuator_index("table")
        self.i_force = self.specimen.actuator_index("force")
        self.interface = np.zeros(1)
        #: the step's signals: x_meas, f_meas, dp_meas (m, N, N), x_command (m), f_command (N),
        #: u_d, u_f (V), the force target (N), a_meas (table accelerometer, m/s²)
        self.signals = np.zeros(9)
        self._cols: list[int] = []
        cd = self.cd or DecouplingController.inert(self.table_spec, dt)
        d = self.specimen.data
        #: what the kernels of :mod:`.compiled` take (the columns are added by :meth:`bind`)
        self.kernel = (self.servo.kernel, self.valves[0].kernel, self.valves[1].kernel,
                       self.cf.kernel, cd.filter.kernel, cd.valve.kernel, self.cd is not None,
                       self.sensors.kernel,
                       np.array([self._i_force, self._i_table_lvdt, self._i_dp, self._i_floor_acc,
                                 self._i_table_acc, self._i_floor_lvdt, self.i_table, self.i_force]),
                       self.disp_ref, self.vel_ref, self.acc_ref, self.signals,
                       d.ctrl, d.actuator_length, d.actuator_velocity, d.actuator_force,
                       self.interface)

    x_meas = property(lambda self: float(self.signals[0]), doc="Table LVDT at the last step, m.")
    f_meas = property(lambda self: float(self.signals[1]), doc="Load cell at the last step, N.")

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.disp_measured",
                "table.acc_true", "force.target", "force.command", "force.measured",
                "table.valve_v", "force.valve_v", "floor1.acc_measured", "floor1.disp_measured",
                "table.stroke", "table.velocity", "table.force",
                "force.stroke", "force.velocity", "force.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table: PID on the displacement reference; force: compensator, then C_f + C_D."""
        x_ref = self.disp_ref[n + 1]
        if self.table_compensator is not None:
            x_ref = self.table_compensator.step(t, x_ref, self.signals[0])
        f_c = self.compensator.step(t, targets[1], self.signals[1])
        drive_valves(self.kernel, n, x_ref, f_c, targets)

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface measurement is floor 1's absolute acceleration."""
        self.specimen.sense()
        self.sensors.read(n + 1)
        take_measurements(self.kernel)
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of step ``n``."""
        record_row(self.kernel, self._record_columns, n, row)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.compiled`), or None for a compensator without a kernel."""
        from .compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """Stroke, velocity and force capacities."""
        return self.interlocks.check(t)


class IdealTableForceLoading(WritesColumns):
    """The ideal loading system: the table imposes ``ü_g`` exactly, the actuator the force.

    The physical storey is simulated in the table's frame: the ground motion acts
    as the inertial load ``−m·ü_g`` and the interface force is applied exactly,
    both as their mean over the step (trapezoidal hold: second-order accurate)
    while the physics advances, and at their end-of-step values when the
    sensors are read. Sensors are exact and undelayed.
    """

    def __init__(self, p: ParamSet, ground_acc: np.ndarray, n_steps: int):
        dt, dtp = loop_steps(p)
        if not p["loop.dt_physics_s"]:
            dtp = dt  # automatic: one RK4 step per control step (the storey alone: ω·Δt ≈ 0.03)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.mass = physical_storey(p)[0]
        self.ground_acc = ground_acc
        self.qfrc = self.specimen.data.qfrc_applied
        self.interface = np.zeros(1)
        self._force = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_true",
                "force.target", "force.command", "force.measured",
                "floor1.acc_measured", "floor1.disp_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Apply ``−m·ü_g`` and the target force (means over the step) to the storey."""
        ag = 0.5 * (self.ground_acc[n] + self.ground_acc[n + 1])
        f_prev, self._force = self._force, targets[1]
        self.qfrc[0] = -self.mass * ag + 0.5 * (f_prev + self._force)

    def measure(self, n: int) -> np.ndarray:
        """Exact absolute acceleration of floor 1 at the end of the step."""
        self.qfrc[0] = -self.mass * self.ground_acc[n + 1] + self._force
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0] = v[0] + self.ground_acc[n + 1]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets equal commands equal measurements."""
        ag = self.ground_acc[n + 1]
        vals = (ag, ag, ag, ag, self._force, self._force, self._force, self.interface[0],
                self.sensors.values[1])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """An ideal loading system has no limits."""
        return None


class PureDelayForceLoading(IdealTableForceLoading):
    """The ideal loading system with the force a pure delay τ late (``force.model = pure-delay``).

    The table imposes ``ü_g`` exactly; the force applied over a step is the
    target of ``t − τ`` (linear interpolation between steps, zero before 0),
    its mean over the step while the physics advances and its end value when
    the sensors are read. What ``vlab stability`` assumes
    (:func:`.planning.jhu_stability`), for the bisection that checks it.
    Stroke, velocity and force for the report are the kinematic ones: the
    table's drift-free reference, floor 1's absolute position, their
    difference quotients, the platform and storey inertia less the force, and
    the force applied.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s².
    n_steps : int
    delay_s : float
        τ, s (≥ 0).
    """

    def __init__(self, p: ParamSet, ground_acc: np.ndarray, n_steps: int, delay_s: float):
        super().__init__(p, ground_acc, n_steps)
        self.dt = loop_steps(p)[0]
        self.delay_steps = float(delay_s) / self.dt
        self.hist = np.zeros(n_steps + 2)
        self.disp_ref, self.vel_ref, _ = displacement_reference(ground_acc, self.dt,
                                                                p["table.highpass_hz"])
        self.m_table = p["table.platform_mass"]
        self.x1 = 0.0

    def columns(self) -> list[str]:
        """The ideal loading system's columns, then the kinematic stroke, velocity, force."""
        return super().columns() + [f"{ch}.{q}" for ch in ("table", "force")
                                    for q in ("stroke", "velocity", "force")]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Store the target force; apply ``−m·ü_g`` and the delayed force (means over the step)."""
        self.hist[n + 1] = targets[1]
        j = n + 1 - self.delay_steps
        ag = 0.5 * (self.ground_acc[n] + self.ground_acc[n + 1])
        self._force = delayed(self.hist, j)
        self.qfrc[0] = -self.mass * ag + 0.5 * (delayed(self.hist, j - 1.0) + self._force)

    def record(self, n: int, row: np.ndarray) -> None:
        """The ideal columns; stroke, velocity and force of the table and the force actuator."""
        super().record(n, row)
        c = self._cols[9:]
        x1_prev = self.x1
        self.x1 = self.disp_ref[n + 1] + self.sensors.values[1]
        a1 = self.interface[0]
        row[c[0]], row[c[1]] = abs(self.disp_ref[n + 1]), abs(self.vel_ref[n + 1])
        row[c[2]] = abs(self.m_table * self.ground_acc[n + 1] + self.mass * a1 - self._force)
        row[c[3]], row[c[4]] = abs(self.x1), abs((self.x1 - x1_prev) / self.dt)
        row[c[5]] = abs(self._force)


class InteractionStep(NamedTuple):
    """Result of :func:`interaction_step_test` (forces after the step, N)."""

    peak_measured_n: float
    peak_physical_n: float
    measured_n: np.ndarray
    physical_n: np.ndarray


def interaction_step_test(p: ParamSet, decoupling: bool, step_m: float = 0.005,
                          duration_s: float = 1.0, control: str = "pid") -> InteractionStep:
    """Seed 001, Fig. 3: a table displacement step with a zero force reference.

    The force actuator should hold zero force while the table moves the
    specimen under it; the decoupling controller C_D removes most of the
    disturbance. The step is taken at t = 0.1 s.

    Parameters
    ----------
    p : ParamSet
    decoupling : bool
        With or without C_D.
    step_m : float
        Table displacement step, m.
    duration_s : float
        Length of the test, s.
    control : {"pid", "tvc"}
        The table's controller: the seed's PID servo (its test), or the lab's
        TVC (with ``p``'s tuning; the step has no velocity or acceleration
        reference, so its feed-forward is idle). C_D acts on the table valve's
        signal, whichever controller makes it.

    Returns
    -------
    InteractionStep
        The load-cell force as measured (with the sensor's noise: its peak
        has a floor of about three noise RMS) and the physical force in the
        load cell, from the step on, with their peaks.
    """
    dt, _ = loop_steps(p)
    n = int(round(duration_s / dt))
    q = ParamSet(PARAMS, {**p.values, "force.decoupling": decoupling})
    dsg, _ = design(p)
    comp = Compensator()
    # the seed's test: the table under its PID servo (or the lab's TVC)
    q = ParamSet(PARAMS, {**q.values, "table.control": control})
    comp.reset(PlantModel(dt=dt))
    loading = TableForceLoading(q, np.zeros(n + 1), comp, dsg, n, np.random.default_rng(0))
    start = int(round(0.1 / dt))
    loading.disp_ref[:] = np.where(np.arange(n + 1) >= start, step_m, 0.0)
    loading.vel_ref[:] = 0.0
    targets = np.zeros(2)
    measured, physical = np.zeros(n), np.zeros(n)
    true_values, i_cell = loading.sensors.true_values, loading._i_force
    for k in range(n):
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        measured[k] = loading.f_meas
        physical[k] = true_values[i_cell]
    measured, physical = measured[start:], physical[start:]
    return InteractionStep(float(np.max(np.abs(measured))), float(np.max(np.abs(physical))),
                           measured, physical)
