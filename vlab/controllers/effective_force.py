r"""Effective force control: a hydraulic force loop with natural-velocity-feedback compensation.

Seed 000, "Effective Force Control -- Velocity Feedback" (Dimig et al.; Zhao et
al.; METHODS.md "Force control of a hydraulic actuator"). Linearised actuator
(:mod:`vlab.loading.hydraulics`, no pressure drop, leakage neglected): spool
``τ_v ẋ_v = u/U − x_v``, flow ``Q = Q_max x_v``, oil column
``ḟ = k_h (Q/A − ẋ_p)`` with ``k_h = 4β_eA²/V_t``. With the valve's velocity
gain ``g_v = Q_max/(A U)`` (m/s per V) the controller

    u = K_p (f_c − f) + κ K_v (ẋ_p + τ_v ẍ_p),   K_p = ω_f / (k_h g_v),   K_v = 1/g_v

gives, for the valve lag compensated by the acceleration term (exactly so for
``τ_v ẍ`` through ``1/(1 + τ_v s)``)::

    f = ω_f/(τ_v s² + s + ω_f) · f_c − (1 − κ) k_h/(τ_v s² + s + ω_f) · s x_p

The second term is the *natural velocity feedback*: through it a force-
controlled actuator acts on the moving specimen, at low frequency, as the
dashpot ``c_a = (1 − κ) k_h/ω_f``. Effective-force testing of
``m ẍ + c ẋ + k x = −m ü_g`` with an uncompensated actuator therefore runs
``m ẍ + (c + c_a) ẋ + k x = −m ü_g``; commanding the extra ``c_a ẋ`` (κ = 1:
adding the flow ``A ẋ_p`` that the piston's motion draws) restores it — the
seed's ``m ẍ + (c + c_a) ẋ + k x = −m ü_g + c_a ẋ``.
"""

from __future__ import annotations

import math

import control as ct

from vlab.errors import InputError
from vlab.loading.hydraulics import HydraulicActuatorSpec

__all__ = ["EffectiveForceControl", "valve_velocity_gain"]


def valve_velocity_gain(spec: HydraulicActuatorSpec) -> float:
    """Piston speed per volt at no load, ``g_v = Q_max/(A·U_max)``, m/(s·V)."""
    return spec.rated_flow_m3_s / (spec.piston_area_m2 * spec.voltage_limit_v)


class EffectiveForceControl:
    """Force loop on the load cell plus velocity (and valve-lag) compensation.

    Parameters
    ----------
    spec : HydraulicActuatorSpec
        The actuator.
    dt : float
        Loop step, s.
    bandwidth_hz : float
        ``ω_f/2π``: the force loop's corner for a rigid reaction, Hz.
    velocity_compensation : float
        ``κ``, the fraction of the natural velocity feedback cancelled (0: a
        plain force loop, 1: full compensation).
    valve_lead : bool
        Add ``τ_v ẍ_p`` to the compensating velocity (cancels the spool lag's
        effect on it; needs an acceleration measurement).

    Raises
    ------
    InputError
        For a non-positive bandwidth or step.
    """

    def __init__(self, spec: HydraulicActuatorSpec, dt: float, bandwidth_hz: float,
                 velocity_compensation: float = 1.0, valve_lead: bool = True):
        if not (bandwidth_hz > 0 and math.isfinite(bandwidth_hz)):
            raise InputError(f"force loop bandwidth {bandwidth_hz!r} Hz must be > 0")
        if not dt > 0:
            raise InputError(f"loop step {dt!r} s must be > 0")
        self.spec = spec
        self.dt = float(dt)
        self.omega = 2.0 * math.pi * float(bandwidth_hz)
        self.g_v = valve_velocity_gain(spec)
        self.k_h = spec.oil_stiffness_n_m
        self.kp = self.omega / (self.k_h * self.g_v)
        self.kappa = float(velocity_compensation)
        self.kv = self.kappa / self.g_v
        self.tau_v = spec.valve_time_constant_s if valve_lead else 0.0

    @property
    def natural_velocity_damping(self) -> float:
        """Apparent low-frequency dashpot ``c_a = (1 − κ) k_h/ω_f`` of the loop, N·s/m."""
        return (1.0 - self.kappa) * self.k_h / self.omega

    def closed_loop_tf(self) -> ct.TransferFunction:
        """``f/f_c = ω_f/(τ_v s² + s + ω_f)`` for a still specimen."""
        tau = self.spec.valve_time_constant_s
        return ct.tf([self.omega], [tau, 1.0, self.omega])

    def step(self, f_command: float, f_measured: float, velocity: float, acceleration: float) -> float:
        """Valve command, V.

        Parameters
        ----------
        f_command : float
            Force wanted, N.
        f_measured : float
            Load-cell force, N.
        velocity : float
            Piston velocity, m/s.
        acceleration : float
            Piston (floor) acceleration, m/s² (used with ``valve_lead``).
        """
        return self.kp * (f_command - f_measured) + self.kv * (velocity + self.tau_v * acceleration)
