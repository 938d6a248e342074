r"""Effective force control: a hydraulic force loop with natural-velocity-feedback compensation.

Seed 000, "Effective Force Control -- Velocity Feedback" (Dimig et al.; Zhao et
al.; METHODS.md "Force control of a hydraulic actuator"). Linearised actuator
(:mod:`vlab.loading.hydraulics`, no pressure drop): spool
``τ_v ẋ_v = u/U − x_v``, flow ``Q = Q_max x_v − C_l P_L``, oil column
``ḟ = k_h (Q/A − ẋ_p)`` with ``k_h = 4β_eA²/V_t``, i.e.
``(s + ω_l) f = k_h g_v u_v − k_h s x_p`` with the valve's velocity gain
``g_v = Q_max/(A U)`` (m/s per V) and the leakage pole ``ω_l = k_h C_l/A²``.
The controller

    u = K_p (e + ω_l ∫e dt) + κ K_v (ẋ_p + τ_lead ẍ_p),   e = f_c − f,
    K_p = ω_f / (k_h g_v),   K_v = 1/g_v

(the integral's zero cancels the leakage pole, so the static gain is 1) gives::

    f = ω_f/(τ_v s² + s + ω_f) · f_c − Z(s) · s x_p,
    Z(s) = k_h s [(1 + τ_v s) − κ (1 + τ_lead s)] / ((s + ω_l)(τ_v s² + s + ω_f))

i.e. ``f/f_c = ω_f/(τ_v s² + s + ω_f)`` and ``f = −Z(jω)·ẋ_p`` from the
specimen's motion (:meth:`EffectiveForceControl.velocity_impedance`). ``Z`` is
the *natural velocity feedback*: for ``ω_l ≪ ω ≪ ω_f`` a force-controlled
actuator acts on the moving specimen as the dashpot ``c_a = (1 − κ) k_h/ω_f``
(plus, for ``κ > 0`` without the lead, the mass ``κ k_h τ_v/ω_f``).
Effective-force testing of ``m ẍ + c ẋ + k x = −m ü_g`` with an uncompensated
actuator therefore runs ``m ẍ + (c + c_a) ẋ + k x = −m ü_g``; commanding the
extra ``c_a ẋ`` (κ = 1: the flow ``A ẋ_p`` that the piston's motion draws,
with ``τ_lead = τ_v`` from a measured acceleration to get it through the
spool lag) restores it — the seed's ``m ẍ + (c + c_a) ẋ + k x = −m ü_g + c_a ẋ``.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from vlab.errors import InputError
from vlab.jit import njit
from vlab.loading.hydraulics import HydraulicActuatorSpec

__all__ = ["EffectiveForceControl", "valve_velocity_gain", "effective_force_step"]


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
        #: leakage pole ω_l = k_h C_l / A², rad/s (cancelled by the integral's zero)
        self.omega_leak = self.k_h * spec.leakage_m3_s_pa / spec.piston_area_m2 ** 2
        #: the integral of the force error (element 0), N
        self._state = np.zeros(1)
        #: what :func:`effective_force_step` takes: ``[ω_l, Δt, K_p, K_v, τ_lead]`` and the state
        self.kernel = (np.array([self.omega_leak, self.dt, self.kp, self.kv, self.tau_v]),
                       self._state)

    def reset(self) -> None:
        """Zero the integral of the force error."""
        self._state[0] = 0.0

    @property
    def natural_velocity_damping(self) -> float:
        """Apparent mid-band dashpot ``c_a = (1 − κ) k_h/ω_f`` of the loop, N·s/m."""
        return (1.0 - self.kappa) * self.k_h / self.omega

    def velocity_impedance(self, freq_hz: float) -> complex:
        """``Z(jω) = −f/ẋ_p`` of the linearised loop (module docstring), N·s/m.

        ``Re Z`` is the apparent dashpot, ``Im Z/ω`` the apparent mass (kg).
        """
        s = 2j * math.pi * float(freq_hz)
        tv = self.spec.valve_time_constant_s
        return complex(self.k_h * s * ((1 + tv * s) - self.kappa * (1 + self.tau_v * s))
                       / ((s + self.omega_leak) * (tv * s * s + s + self.omega)))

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
        return effective_force_step(self.kernel, f_command, f_measured, velocity, acceleration)


@njit
def effective_force_step(control, f_command: float, f_measured: float, velocity: float,
                         acceleration: float) -> float:
    """One step of :class:`EffectiveForceControl` (a kernel): the valve command, V.

    Parameters
    ----------
    control : tuple
        :attr:`EffectiveForceControl.kernel`; its integral is advanced.
    f_command : float
        Force wanted, N.
    f_measured : float
        Load-cell force, N.
    velocity : float
        Piston velocity, m/s.
    acceleration : float
        Piston (floor) acceleration, m/s².
    """
    c, state = control
    omega_leak, dt, kp, kv, tau_v = c[0], c[1], c[2], c[3], c[4]
    e = f_command - f_measured
    state[0] += omega_leak * e * dt
    return kp * (e + state[0]) + kv * (velocity + tau_v * acceleration)
