"""vrths-benchmark's pure-delay actuator (``actuator.model = pure-delay``, and ``--ideal``).

The servo-hydraulic actuator is the displacement kind's loading system
(:func:`.specimen.servo_rig`); the instability monitor is the kind's
(:mod:`vlab.labs.displacement.interlock`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab.labs.displacement.interlock import InstabilityMonitor
from vlab.params import ParamSet
from vlab.record import WritesColumns
from vlab.specimen import Specimen

from .parameters import loop_steps
from .plant import PlantParameters
from .specimen import build_physical, built_specimen


_LOADING_COLUMNS = ["actuator.target", "actuator.command", "actuator.measured",
                    "actuator.force_measured", "actuator.valve_v", "actuator.stroke",
                    "actuator.velocity", "actuator.force", "interface.spurious_energy",
                    "specimen.stiffness", "specimen.damping", "specimen.mass"]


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
