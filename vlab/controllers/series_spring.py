r"""Dynamic force control through a series spring with displacement feedback (seed 000).

The actuator is under displacement control and pushes on the specimen through
a soft spring ``k_s`` (series elasticity); the force is ``f = k_s (x_p − x_s)``
with ``x_p`` the piston and ``x_s`` the specimen's point of attachment. To
apply ``f_c`` the piston is commanded to the desired spring deformation plus
the measured specimen displacement (the "structure displacement feedback")::

    x_c = x_s,meas + f_c / k_s

and a P loop with velocity feed-forward drives the piston,
``u = K_d (x_c − x_p) + κ_ff ẋ_c/g_v`` with ``K_d = ω_d/g_v``. For the spool
lag ``τ_v`` and a kinematic piston (``ẋ_p = g_v x_v U``)::

    x_p/x_c = (κ_ff s + ω_d) / (τ_v s² + s + ω_d)

so ``f = k_s (x_p − x_s)`` follows ``f_c`` with that lag, and the error from the
specimen's own motion is ``k_s (x_p/x_c − 1) x_s`` — through a *soft* spring
``k_s`` instead of the oil column ``k_h`` of a force loop, which is what makes
series elasticity forgiving of control–structure interaction.
"""

from __future__ import annotations

import math

import control as ct

from vlab.controllers.effective_force import valve_velocity_gain
from vlab.errors import InputError
from vlab.loading.hydraulics import HydraulicActuatorSpec

__all__ = ["SeriesSpringForceControl"]


class SeriesSpringForceControl:
    """Force through a series spring: desired deformation plus displacement feedback.

    Parameters
    ----------
    spec : HydraulicActuatorSpec
        The actuator.
    dt : float
        Loop step, s.
    spring_stiffness : float
        ``k_s``, N/m.
    bandwidth_hz : float
        ``ω_d/2π`` of the piston displacement loop, Hz.
    velocity_feedforward : float
        ``κ_ff``, fraction of the command velocity fed forward (0 … 1.5).

    Raises
    ------
    InputError
        For a non-positive stiffness, bandwidth or step.
    """

    def __init__(self, spec: HydraulicActuatorSpec, dt: float, spring_stiffness: float,
                 bandwidth_hz: float, velocity_feedforward: float = 1.0):
        for label, v in (("series spring stiffness", spring_stiffness),
                         ("displacement loop bandwidth", bandwidth_hz), ("loop step", dt)):
            if not (v > 0 and math.isfinite(v)):
                raise InputError(f"{label} {v!r} must be > 0")
        self.spec = spec
        self.dt = float(dt)
        self.k_s = float(spring_stiffness)
        self.omega = 2.0 * math.pi * float(bandwidth_hz)
        self.g_v = valve_velocity_gain(spec)
        self.kd = self.omega / self.g_v
        self.kff = float(velocity_feedforward) / self.g_v
        self.kappa_ff = float(velocity_feedforward)
        self.reset()

    def reset(self) -> None:
        """Forget the previous command."""
        self._x_prev = None
        self.x_command = 0.0

    def closed_loop_tf(self) -> ct.TransferFunction:
        """``x_p/x_c = f/f_c`` (still specimen): ``(κ_ff s + ω_d)/(τ_v s² + s + ω_d)``."""
        tau = self.spec.valve_time_constant_s
        return ct.tf([self.kappa_ff, self.omega], [tau, 1.0, self.omega])

    def step(self, f_command: float, x_specimen: float, x_piston: float) -> float:
        """Valve command, V.

        Parameters
        ----------
        f_command : float
            Force wanted, N.
        x_specimen : float
            Measured displacement of the attachment point (same frame as the piston), m.
        x_piston : float
            Measured piston displacement, m.
        """
        xc = x_specimen + f_command / self.k_s
        xp = self._x_prev if self._x_prev is not None else xc
        self._x_prev = xc
        self.x_command = xc
        return self.kd * (xc - x_piston) + self.kff * (xc - xp) / self.dt
