"""The loading systems of vrths-benchmark.

The servo-hydraulic actuator or the ideal delayed one, and the instability monitor.
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab.controllers.base import Compensator
from vlab.jit import njit
from vlab.hybrid.benchmark_partition import DisplacementInterfacePartition
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.params import ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

from .parameters import ACTUATORS, loop_steps
from .plant import PlantParameters
from .specimen import ServoHydraulicSetup, build_physical, built_specimen, setup_read


class InstabilityMonitor:
    """Energy detector of a delay-driven instability of the hybrid loop.

    Energy balance of the hybrid structure (numerical part plus specimen):

        ΔE_mech + E_d = E_in + E_s,   E_s = ∫ F_m (ẋ_m − ẋ_d) dt,

    ``E_in`` the ground motion's input, ``E_d`` what the damping dissipates
    and ``E_s`` the energy the interface *injects*: the work of the measured
    force on the tracking error (after the energy-error monitors of Mosqueda,
    Stojadinovic & Mahin 2007). A lag τ injects ``π k_e A² sin ωτ`` per cycle
    where the damping dissipates ``π c ω A²``: for the mode that goes unstable
    first, ``E_s/E_d ≈ τ/τ_cr`` whether the response grows or decays (the
    delay is a negative damping ``≈ k_e τ``; Horiuchi's view). The monitor
    trips when ``E_s > ratio·E_d`` (and ``E_s > floor``) has held for
    ``hold_s``: with ``ratio = 1``, when the loop's negative damping outweighs
    the structure's damping. The hold skips the first cycles of a record,
    when the ratio is not yet settled (it overshoots for a fraction of a
    second even in stable tests).

    Parameters
    ----------
    ratio : float
        Multiple of the dissipated energy that ``E_s`` may reach (0: off).
    floor : float
        Energy below which it never trips, J (above what sensor noise makes).
    hold_s : float
        How long the condition must hold, s.
    partition : DisplacementInterfacePartition
        Its ``energy_dissipated`` (J) is read.
    """

    def __init__(self, ratio: float, floor: float, hold_s: float, partition):
        self.ratio = float(ratio)
        self.floor = float(floor)
        self.hold = float(hold_s)
        self.partition = partition
        # [E_s J, since s (−1: condition not holding), last x_m m, last x_d m, last F_m N]
        self._state = np.array([0.0, -1.0, 0.0, 0.0, 0.0])
        #: what :func:`monitor_update` and :func:`monitor_within` take (the partition's
        #: energies: ``energy_state[1]`` is the dissipated energy)
        self.kernel = (np.array([self.ratio, self.floor, self.hold]), self._state,
                       partition.energy_state)

    @property
    def spurious(self) -> float:
        """``E_s``, the energy the interface has injected so far, J."""
        return float(self._state[0])

    def update(self, x_d: float, x_m: float, f_m: float) -> None:
        """Add one step's work of the measured force on the tracking error.

        Parameters
        ----------
        x_d : float
            Target (desired) displacement, m.
        x_m : float
            Measured displacement, m.
        f_m : float
            Measured force, N.
        """
        monitor_update(self.kernel, float(x_d), float(x_m), float(f_m))

    def check(self, t: float):
        """The reason to stop, or None.

        Parameters
        ----------
        t : float
            Time of the step, s.
        """
        if monitor_within(self.kernel, float(t)):
            return None
        es, since = self.spurious, float(self._state[1])
        e_d = self.partition.energy_dissipated
        return (f"instability: the interface has injected more energy than "
                f"{self.ratio:g} × what the structure's damping dissipates since "
                f"t={since:.3f} s ({es:.3g} J against {e_d:.3g} J; negative net "
                f"damping: the loop's delay exceeds its critical delay) at t={t:.3f} s")


@njit
def monitor_update(monitor, x_d: float, x_m: float, f_m: float) -> None:
    """:meth:`InstabilityMonitor.update` (a kernel): the step's work of F_m on the tracking error.

    Parameters
    ----------
    monitor : tuple
        :attr:`InstabilityMonitor.kernel`.
    x_d, x_m : float
        Target and measured displacement, m.
    f_m : float
        Measured force, N.
    """
    st = monitor[1]
    st[0] += 0.5 * (f_m + st[4]) * ((x_m - st[2]) - (x_d - st[3]))
    st[2] = x_m
    st[3] = x_d
    st[4] = f_m


@njit
def monitor_within(monitor, t: float) -> bool:
    """:meth:`InstabilityMonitor.check` (a kernel): False once it trips (the hold has run out).

    Parameters
    ----------
    monitor : tuple
        :attr:`InstabilityMonitor.kernel`; the start of the condition is kept.
    t : float
        Time of the step, s.
    """
    par, st, energy = monitor
    ratio, floor, hold = par[0], par[1], par[2]
    if ratio <= 0.0:
        return True
    es = st[0]
    e_d = energy[1]
    if es > floor and es > ratio * e_d:
        if st[1] < 0.0:
            st[1] = t
        elif t - st[1] >= hold:
            return False
    else:
        st[1] = -1.0
    return True


_LOADING_COLUMNS = ["actuator.target", "actuator.command", "actuator.measured",
                    "actuator.force_measured", "actuator.valve_v", "actuator.stroke",
                    "actuator.velocity", "actuator.force", "interface.spurious_energy",
                    "specimen.stiffness", "specimen.damping", "specimen.mass"]


class ServoHydraulicLoading(WritesColumns):
    """The realistic loading system: compensator, servo-controller, valve, MuJoCo, DAQ.

    The interface measurement returned to the partition is the load-cell force.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
        The plant built (nominal or drawn).
    compensator : Compensator
        Already reset on the channel's model.
    n_steps : int
    rng : numpy.random.Generator
    monitor : InstabilityMonitor
    """

    def __init__(self, p: ParamSet, pp: PlantParameters, compensator: Compensator,
                 n_steps: int, rng: np.random.Generator, monitor: InstabilityMonitor):
        self.setup = ServoHydraulicSetup(p, pp, n_steps, rng)
        self.specimen = self.setup.specimen
        self.compensator = compensator
        self.monitor = monitor
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, (self.setup.spec,))
        self.interface = np.zeros(1)
        # [target m, command m] of the last step
        self._io = np.zeros(2)
        self._cols: list[int] = []
        self._col_index = np.zeros(len(_LOADING_COLUMNS), dtype=np.int64)   # set by bind
        s, d = self.setup, self.specimen.data
        #: what :func:`servo_hydraulic_measure` and :func:`servo_hydraulic_record` take
        self.kernel = (s.kernel, monitor.kernel, self._io, self.interface, self._col_index,
                       np.array([s.k_e, s.c_e, s.m_e]), d.actuator_length, d.actuator_velocity,
                       d.actuator_force, s.i_act)

    @property
    def target(self) -> float:
        """Target displacement of the last step, m."""
        return float(self._io[0])

    @property
    def x_c(self) -> float:
        """Command displacement of the last step (after compensation), m."""
        return float(self._io[1])

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return list(_LOADING_COLUMNS)

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the target, then servo-controller and valve.

        Parameters
        ----------
        n : int
            Step (0-based).
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``targets[0]``: the displacement due at ``t``, m.
        """
        x_t = float(targets[0])
        io = self._io
        io[0] = x_t
        s = self.setup
        io[1] = x_c = self.compensator.step(t, x_t, s.x_meas)
        s.command(x_c)

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface measurement is the load-cell force.

        Parameters
        ----------
        n : int
            Step (0-based).

        Returns
        -------
        ndarray
            ``[F_m]``, N.
        """
        s = self.setup
        s.read(n)
        x_meas, f_meas = s.x_meas, s.f_meas
        self.monitor.update(self.target, x_meas, f_meas)
        self.interface[0] = f_meas
        return self.interface

    def bind(self, record) -> None:
        """Look up the record's column indices once (outside the loop).

        Parameters
        ----------
        record : vlab.record.Record
        """
        super().bind(record)
        self._col_index[:] = self._cols

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of a step.

        Parameters
        ----------
        n : int
            Step (0-based).
        row : ndarray
            The record row of the step.
        """
        servo_hydraulic_record(self.kernel, row)

    def check(self, t: float):
        """Stroke, velocity and force capacities, then the instability monitor.

        Parameters
        ----------
        t : float
            Time of the step, s.
        """
        return self.interlocks.check(t) or self.monitor.check(t)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Steps ``start … stop − 1`` in one compiled call, or None (:mod:`vlab.hybrid.loop`).

        Compiled for this lab's own partition with a matrix integrator (every
        built-in one), the default compensator ``ats`` and watchdogs whose
        valves keep their spool in an array; None otherwise (the loop then runs
        the plain steps).

        Parameters
        ----------
        partition : DisplacementInterfacePartition
        rows : ndarray
            The record's data, one row per step.
        qpos : ndarray
            The loop's joint-position history, one row per step.
        watchdogs : vlab.watchdogs.Watchdogs or None
        """
        from .compiled import steps_for
        return steps_for(self, partition, rows, qpos, watchdogs)


@njit
def servo_hydraulic_measure(loading, n: int) -> None:
    """:meth:`ServoHydraulicLoading.measure` in compiled steps: the DAQ, the monitor, the interface force.

    The Python method calls the parts' Python methods instead (a lab fault may
    replace one of them; the loop runs plain steps from the first fault on).

    Parameters
    ----------
    loading : tuple
        :attr:`ServoHydraulicLoading.kernel`.
    n : int
        Step (0-based).
    """
    setup, monitor, io, interface = loading[0], loading[1], loading[2], loading[3]
    setup_read(setup, n)
    meas = setup[1]
    monitor_update(monitor, io[0], meas[0], meas[1])
    interface[0] = meas[1]


@njit
def servo_hydraulic_record(loading, row) -> None:
    """:meth:`ServoHydraulicLoading.record` (a kernel): the step's loading columns into ``row``.

    Parameters
    ----------
    loading : tuple
        :attr:`ServoHydraulicLoading.kernel`.
    row : ndarray
        The record row of the step.
    """
    (setup, monitor, io, _interface, cols, specimen, length, velocity, force,
     i) = loading
    meas = setup[1]
    row[cols[0]] = io[0]
    row[cols[1]] = io[1]
    row[cols[2]] = meas[0]
    row[cols[3]] = meas[1]
    row[cols[4]] = meas[2]
    row[cols[5]] = length[i]
    row[cols[6]] = velocity[i]
    row[cols[7]] = force[i]
    row[cols[8]] = monitor[1][0]
    row[cols[9]] = specimen[0]
    row[cols[10]] = specimen[1]
    row[cols[11]] = specimen[2]


class DelayedActuatorLoading(WritesColumns):
    """An ideal actuator that imposes the command exactly, a pure delay τ late.

    The specimen's displacement at ``t`` is the command at ``t − τ`` (linear
    interpolation between command samples for a delay that is not a whole
    number of steps); its velocity and acceleration are central differences
    of the command history (one-sided, second order, when τ < Δt). The
    load-cell force is MuJoCo's inverse dynamics of the specimen on that
    motion (``m_e ẍ + c_e ẋ + k_e x``). With τ = 0 and exact sensors it is the
    ``--ideal`` loading system.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
    compensator : Compensator or None
        None: the command is the target (``--ideal``).
    n_steps : int
    rng : numpy.random.Generator
    delay_s : float
        τ, s.
    exact_sensors : bool
    monitor : InstabilityMonitor or None
    """

    def __init__(self, p: ParamSet, pp: PlantParameters, compensator, n_steps: int,
                 rng: np.random.Generator, delay_s: float, exact_sensors: bool,
                 monitor: InstabilityMonitor | None):
        dt, _ = loop_steps(p)
        self.dt = dt
        # the imposed motion overwrites the state every step: one physics step suffices
        self.specimen = Specimen(build_physical(p, True, pp), dt, dt)
        self.m_e, self.c_e, self.k_e = built_specimen(self.specimen.model)
        self._m, self._d = self.specimen.model, self.specimen.data
        self.compensator = compensator
        self.monitor = monitor
        self.plant = pp
        self.delay_steps = float(delay_s) / dt
        self.hist = np.zeros(n_steps + 2)
        sig_x = 0.0 if exact_sensors else p["sensors.lvdt_noise"]
        sig_f = 0.0 if exact_sensors else p["sensors.force_noise"]
        self._noise = rng.standard_normal((n_steps + 1, 2)) * np.array([sig_x, sig_f])
        self.stroke = p["actuator.stroke"]
        self.interface = np.zeros(1)
        self.target = self.x_c = 0.0
        self.x_meas = self.f_meas = 0.0
        self.x = self.v = self.f = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return list(_LOADING_COLUMNS)

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Store the command due at ``t``; hold the last force while MuJoCo steps.

        Parameters
        ----------
        n : int
            Step (0-based).
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``targets[0]``: the displacement due at ``t``, m.
        """
        self.target = x_t = float(targets[0])
        comp = self.compensator
        self.x_c = x_c = comp.step(t, x_t, self.x_meas) if comp is not None else x_t
        self.hist[n + 1] = x_c
        self._d.qfrc_applied[0] = self.f

    def _at(self, j: float, last: int) -> float:
        """Command at (fractional) sample ``j``; rest before 0; no later than ``last``."""
        if j <= 0.0:
            return 0.0
        i = int(j)
        fr = j - i
        h = self.hist
        if fr == 0.0 or i >= last:
            return float(h[min(i, last)])
        return float(h[i] + fr * (h[i + 1] - h[i]))

    def measure(self, n: int) -> np.ndarray:
        """Impose the delayed motion, read the force by inverse dynamics.

        Parameters
        ----------
        n : int
            Step (0-based).

        Returns
        -------
        ndarray
            ``[F_m]``, N.
        """
        last = n + 1
        j = last - self.delay_steps
        dt = self.dt
        x = self._at(j, last)
        if j + 1.0 <= last:   # centred differences
            xp, xm = self._at(j + 1.0, last), self._at(j - 1.0, last)
            v = (xp - xm) / (2 * dt)
            a = (xp - 2 * x + xm) / (dt * dt)
        else:                 # one-sided, second order
            x1, x2, x3 = self._at(j - 1.0, last), self._at(j - 2.0, last), self._at(j - 3.0, last)
            v = (3 * x - 4 * x1 + x2) / (2 * dt)
            a = (2 * x - 5 * x1 + 4 * x2 - x3) / (dt * dt)
        d = self._d
        d.qpos[0], d.qvel[0], d.qacc[0] = x, v, a
        mujoco.mj_inverse(self._m, d)
        f = float(d.qfrc_inverse[0])
        self.x, self.v, self.f = x, v, f
        nz = self._noise[n + 1]
        self.x_meas = x + nz[0]
        self.f_meas = f + nz[1]
        if self.monitor is not None:
            self.monitor.update(self.target, self.x_meas, self.f_meas)
        self.interface[0] = self.f_meas
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and the imposed motion of a step.

        Parameters
        ----------
        n : int
            Step (0-based).
        row : ndarray
            The record row of the step.
        """
        es = self.monitor.spurious if self.monitor is not None else 0.0
        vals = (self.target, self.x_c, self.x_meas, self.f_meas, 0.0, self.x, self.v, self.f, es,
                self.k_e, self.c_e, self.m_e)
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """Stroke, then the instability monitor (none for ``--ideal``).

        Parameters
        ----------
        t : float
            Time of the step, s.
        """
        if abs(self.x) > self.stroke:
            return (f"actuator 'actuator' stroke limit {self.stroke:g} m exceeded at t={t:.3f} s "
                    f"(x={self.x:.4g} m)")
        return self.monitor.check(t) if self.monitor is not None else None


def _monitor(p: ParamSet, partition: DisplacementInterfacePartition) -> InstabilityMonitor:
    return InstabilityMonitor(p["interlock.energy_ratio"], p["interlock.energy_floor"],
                              p["interlock.hold_s"], partition)
