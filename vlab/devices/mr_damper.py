"""A large-scale MR damper: Spencer's phenomenological Bouc–Wen model, current driver and coil.

The damper of seed 002 (a 200-kN magnetorheological damper; LABS.md,
lehigh-3story / lehigh-9story). Its force for a stroke ``x`` (m) and stroke
velocity ``ẋ`` (m/s) is Spencer et al.'s (1997) phenomenological model::

    F = c1·ẏ + k1·(x − x0)
    ż = −γ|ẋ − ẏ| z |z|^(n−1) − β(ẋ − ẏ)|z|^n + A(ẋ − ẏ)
    ẏ = (α z + c0 ẋ + k0 (x − y)) / (c0 + c1)

with three parameters functions of the coil current ``i`` (A)::

    α(i)  = αA e^(αB |i|) + αC e^(αD |i|)
    c0(i) = c0A e^(c0B |i|) + c0C e^(c0D |i|)
    c1(i) = c1A √|i| + c1B

(``|i|``: the yield stress of the fluid follows the magnitude of the field,
so a backdriven, negative current acts like a positive one.) The current
comes through two first-order lags in series: the PWM current driver
``H(s) = I_PWM/U = 1/(1 + τ s)`` and the coil ``G(s) = I/I_PWM =
1/(1 + (L/R) s)`` whose inductance depends on the current (below).

Integration
-----------
The model is stiff: with the published parameters the Bouc–Wen variable
relaxes at a rate of about ``2(β+γ)|z||ẋ − ẏ| ≈ 2800·|ẋ| s⁻¹`` and
``c1 = 15 000 kN·s/m`` makes the internal displacement ``y`` nearly rigid.
:meth:`MRDamper.advance` does not step these equations explicitly. It writes
the model in the *internal stroke* ``u = x − y``::

    u̇ = ẋ − ẏ = (c1 ẋ − α z − k0 u) / (c0 + c1)
    dz/du = A − (β + γ sgn(z·du)) z²                 (n = 2)

For ``n = 2`` the second line is a scalar Riccati equation in ``u``, solved
in closed form (``tanh``, linear or ``tan`` branch, split where ``z`` changes
sign): over one step ``z`` is exact for the stroke increment ``Δu``, however
large the stiffness. ``Δu`` itself is a slow quantity (its dependence on
``z`` has a rate ``A·α/(c0+c1) ≈ 14 s⁻¹``) and is taken by Heun's
predictor–corrector with the stroke velocity varying linearly over the step.
The currents are stepped exactly (two lags in series, command held). The
scheme is second order, stable at any step, and converges to a tight
reference integration (tests: energy dissipated per cycle against an
implicit Radau integration with ``rtol = 1e-10``). Other exponents ``n`` use
the same structure with ``dz/du`` integrated by RK4 sub-steps.

Coil inductance
---------------
The seed writes the coil's inductance as ``L(i) = R·i/(di/dt) + L0``, the
effective inductance identified from the measured rate of current rise on top
of a constant part ``L0``. Read literally the formula is circular (it makes
the lag's steady-state gain 1/2), so vlab uses what it describes: an
effective inductance that falls with the current as the magnetic circuit
saturates, ``L(i) = L0 + L_s / (1 + (i/i_s)²)``, and the coil time constant
``L(i)/R`` frozen over each step. The numbers are *(choice)*: R = 5 Ω,
L0 = 0.1 H, L_s = 0.15 H, i_s = 2.5 A (coil time constant 50 ms at zero
current, 23 ms at 7.5 A), a PWM driver with τ = 10 ms and 1 A/V. They make
the damper's force answer a step command in some 60–100 ms, as large MR
dampers do, which is what overdriving and backdriving are for.

Units: N, m, s, A, V inside; the published parameters are in kN and converted
in :class:`SpencerParameters` (its defaults are the seed's Table 1 in SI).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlab.errors import InputError

__all__ = ["SpencerParameters", "CurrentDriver", "MRDamper", "bouc_wen_increment",
           "simulate_prescribed"]

_EDGE = 1.0 - 1e-15


@dataclass(frozen=True)
class SpencerParameters:
    """Parameters of Spencer's phenomenological model, SI units.

    Defaults: the seed's identified parameters of the 200-kN dampers (LABS.md),
    kN converted to N.

    Attributes
    ----------
    alpha_a, alpha_c : float
        Amplitudes of α(i), N.
    alpha_b, alpha_d : float
        Exponents of α(i), 1/A.
    c0_a, c0_c : float
        Amplitudes of c0(i), N·s/m.
    c0_b, c0_d : float
        Exponents of c0(i), 1/A.
    c1_a : float
        c1(i) = c1_a·√|i| + c1_b, N·s/(m·√A).
    c1_b : float
        N·s/m.
    k0, k1 : float
        Stiffnesses, N/m (k1: the accumulator).
    x0 : float
        Initial displacement of the accumulator spring k1, m.
    beta, gamma : float
        Bouc–Wen shape parameters (the seed's m⁻¹; with ``n = 2`` their unit
        is that of 1/z²).
    a : float
        Bouc–Wen A (dimensionless).
    n : float
        Bouc–Wen exponent.
    """

    alpha_a: float = 688.0e3
    alpha_b: float = 0.006
    alpha_c: float = -698.0e3
    alpha_d: float = -0.9
    c0_a: float = 201.0e3
    c0_b: float = 0.1
    c0_c: float = -109.0e3
    c0_d: float = -2.1
    c1_a: float = 100.0e3
    c1_b: float = 15000.0e3
    k0: float = 60.0
    k1: float = 60.0
    x0: float = 0.01
    beta: float = 3000.0
    gamma: float = 3000.0
    a: float = 337.0
    n: float = 2.0

    def __post_init__(self) -> None:
        for name in ("c1_b", "a", "n"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"MR damper parameter {name}={v!r} must be a finite number > 0")
        if not self.beta + self.gamma > 0:
            raise InputError(f"MR damper parameters beta={self.beta!r}, gamma={self.gamma!r}: "
                             "beta + gamma must be > 0 (a bounded hysteresis)")

    def alpha(self, current_a: float) -> float:
        """α(i), N (the Bouc–Wen force scale)."""
        i = abs(current_a)
        return self.alpha_a * math.exp(self.alpha_b * i) + self.alpha_c * math.exp(self.alpha_d * i)

    def c0(self, current_a: float) -> float:
        """c0(i), N·s/m (viscous damping at large velocity)."""
        i = abs(current_a)
        return self.c0_a * math.exp(self.c0_b * i) + self.c0_c * math.exp(self.c0_d * i)

    def c1(self, current_a: float) -> float:
        """c1(i), N·s/m (the dashpot that produces the roll-off at low velocity)."""
        return self.c1_a * math.sqrt(abs(current_a)) + self.c1_b

    @property
    def z_ultimate(self) -> float:
        """Asymptote of z under monotonic loading, ``(A/(β+γ))^(1/n)``."""
        return (self.a / (self.beta + self.gamma)) ** (1.0 / self.n)

    def yield_force(self, current_a: float) -> float:
        """``α(i)·z_ult``: the hysteretic force after yield, N (the force at zero velocity)."""
        return self.alpha(current_a) * self.z_ultimate

    def high_velocity_force(self, current_a: float, velocity_m_s: float) -> float:
        """Closed-form force on the post-yield branch at a steady velocity, N.

        For ``c1 ≫ c0`` and a stroke long after yield, ``ẏ ≈ (α z_ult + c0 ẋ)/(c0 + c1)``
        and ``F = c1 ẏ``; ``k0``, ``k1`` neglected.

        Parameters
        ----------
        current_a : float
            Coil current, A.
        velocity_m_s : float
            Stroke velocity, m/s (its sign gives the branch).
        """
        c0, c1 = self.c0(current_a), self.c1(current_a)
        f = (self.alpha(current_a) * self.z_ultimate * math.copysign(1.0, velocity_m_s)
             + c0 * velocity_m_s)
        return c1 / (c0 + c1) * f


@dataclass(frozen=True)
class CurrentDriver:
    """The PWM current driver and the damper's coil *(choice, see the module notes)*.

    Attributes
    ----------
    time_constant_s : float
        τ of the PWM driver ``H(s) = 1/(1 + τ s)``, s.
    gain_a_per_v : float
        Current per volt of command, A/V.
    max_current_a : float
        Output range of the driver (±), A.
    resistance_ohm : float
        Coil resistance R, Ω.
    inductance_h : float
        Constant part of the coil inductance L0, H.
    saturable_inductance_h : float
        Part of the inductance lost as the magnetic circuit saturates, H.
    saturation_current_a : float
        Current at which half of ``saturable_inductance_h`` is lost, A.
    """

    time_constant_s: float = 0.010
    gain_a_per_v: float = 1.0
    max_current_a: float = 7.5
    resistance_ohm: float = 5.0
    inductance_h: float = 0.10
    saturable_inductance_h: float = 0.15
    saturation_current_a: float = 2.5

    def __post_init__(self) -> None:
        for name in ("time_constant_s", "gain_a_per_v", "max_current_a", "resistance_ohm",
                     "inductance_h", "saturation_current_a"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"current driver {name}={v!r} must be a finite number > 0")
        if not (math.isfinite(self.saturable_inductance_h) and self.saturable_inductance_h >= 0):
            raise InputError(f"current driver saturable_inductance_h="
                             f"{self.saturable_inductance_h!r} H must be >= 0")

    def inductance(self, current_a: float) -> float:
        """Effective coil inductance ``L(i)``, H."""
        r = current_a / self.saturation_current_a
        return self.inductance_h + self.saturable_inductance_h / (1.0 + r * r)

    def coil_time_constant(self, current_a: float) -> float:
        """``L(i)/R``, s."""
        return self.inductance(current_a) / self.resistance_ohm


def _riccati(z: float, s: float, a: float, b: float) -> float:
    """Solve ``dz/ds = a − b z²`` over ``s`` from ``z`` (a > 0), no sign change of ``z·s`` assumed."""
    if b > 0.0:
        r = math.sqrt(a / b)
        q = z / r
        if q >= _EDGE:
            q = _EDGE
        elif q <= -_EDGE:
            q = -_EDGE
        return r * math.tanh(math.sqrt(a * b) * s + math.atanh(q))
    if b == 0.0:
        return z + a * s
    r = math.sqrt(-a / b)
    return r * math.tan(math.sqrt(-a * b) * s + math.atan(z / r))


def _distance_to_zero(zabs: float, a: float, b: float) -> float:
    """Stroke ``|s|`` that brings ``|z|`` to 0 under ``dz/ds = a − b z²`` moving against ``z``."""
    if b > 0.0:
        r = math.sqrt(a / b)
        q = min(zabs / r, _EDGE)
        return math.atanh(q) / math.sqrt(a * b)
    if b == 0.0:
        return zabs / a
    r = math.sqrt(-a / b)
    return math.atan(zabs / r) / math.sqrt(-a * b)


def bouc_wen_increment(z: float, du: float, a: float, beta: float, gamma: float) -> float:
    """Exact Bouc–Wen variable after an internal stroke increment ``du`` (exponent n = 2).

    ``dz/du = A − (β + γ·sgn(z·du))·z²``: on unloading (``z·du < 0``) the
    branch ``b = β − γ`` runs until ``z`` reaches zero, then the loading branch
    ``b = β + γ``; each is a Riccati equation with a closed-form solution.

    Parameters
    ----------
    z : float
        Bouc–Wen variable before the increment.
    du : float
        Increment of ``u = x − y``, m.
    a, beta, gamma : float
        A, β, γ of the model.

    Returns
    -------
    float
        ``z`` after the increment.
    """
    if du == 0.0:
        return z
    if z * du < 0.0:
        b = beta - gamma
        dist = _distance_to_zero(abs(z), a, b)
        if abs(du) <= dist:
            return _riccati(z, du, a, b)
        du -= math.copysign(dist, du)
        z = 0.0
    return _riccati(z, du, a, beta + gamma)


def _bouc_wen_rk4(z: float, du: float, p: SpencerParameters) -> float:
    """``dz/du`` for a general exponent n, by RK4 sub-steps small against the relaxation length."""
    relax = p.a ** (1.0 - 1.0 / p.n) * (p.beta + abs(p.gamma)) ** (1.0 / p.n) * p.n
    m = max(1, int(math.ceil(abs(du) * relax / 0.2)))
    h = du / m
    sg = 1.0 if du > 0 else -1.0
    n, a, beta, gamma = p.n, p.a, p.beta, p.gamma

    def f(zz: float) -> float:
        az = abs(zz)
        return a - gamma * sg * zz * az ** (n - 1.0) - beta * az ** n

    for _ in range(m):
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        z += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    return z


class MRDamper:
    """State and force of one MR damper with its current driver and coil.

    The caller gives the stroke ``x`` (relative displacement of the damper's
    two ends, m) and its velocity; :meth:`force` returns the damper force
    (N, positive in the direction of positive stroke: it resists a positive
    velocity), :meth:`advance` moves the internal states over a step.

    Parameters
    ----------
    params : SpencerParameters, optional
        Model parameters (default: the seed's).
    driver : CurrentDriver, optional
        Current driver and coil (default: the documented choice).

    Attributes
    ----------
    z : float
        Bouc–Wen variable.
    u : float
        Internal stroke ``x − y``, m.
    current : float
        Coil current i, A.
    driver_current : float
        PWM driver output I_PWM, A.
    command_v : float
        Command held on the driver, V.
    """

    def __init__(self, params: SpencerParameters | None = None,
                 driver: CurrentDriver | None = None) -> None:
        self.params = params if params is not None else SpencerParameters()
        self.driver = driver if driver is not None else CurrentDriver()
        p = self.params
        self._exact = p.n == 2.0
        self._a, self._beta, self._gamma = p.a, p.beta, p.gamma
        # loading branch b = β + γ > 0: z = r·tanh(k·s + atanh(z/r))
        self._r_load = math.sqrt(p.a / (p.beta + p.gamma))
        self._k_load = math.sqrt(p.a * (p.beta + p.gamma))
        self._k0, self._k1, self._x0 = p.k0, p.k1, p.x0
        self._tau_d = self.driver.time_constant_s
        self._decay_h = -1.0
        self._ed = 0.0
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """At rest: no hysteretic force, no current, internal stroke zero."""
        self.z = 0.0
        self.u = 0.0
        self.current = 0.0
        self.driver_current = 0.0
        self.command_v = 0.0
        self._i_cmd = 0.0
        self._i_refreshed = -1.0
        self._refresh()

    def get_state(self) -> tuple:
        """The complete state (internal variables, currents, command), for :meth:`set_state`."""
        return (self.z, self.u, self.current, self.driver_current, self.command_v, self._i_cmd,
                self.alpha, self.c0, self.c1, self._den, self._tau_c, self._i_refreshed)

    def set_state(self, state: tuple) -> None:
        """Restore a state saved by :meth:`get_state`."""
        (self.z, self.u, self.current, self.driver_current, self.command_v, self._i_cmd,
         self.alpha, self.c0, self.c1, self._den, self._tau_c, self._i_refreshed) = state

    def _refresh(self) -> None:
        """Current-dependent parameters at the present coil current (skipped if it has not moved)."""
        i = abs(self.current)
        if abs(i - self._i_refreshed) <= 1e-9:
            return
        self._i_refreshed = i
        p, d = self.params, self.driver
        exp = math.exp
        self.alpha = p.alpha_a * exp(p.alpha_b * i) + p.alpha_c * exp(p.alpha_d * i)
        self.c0 = p.c0_a * exp(p.c0_b * i) + p.c0_c * exp(p.c0_d * i)
        self.c1 = p.c1_a * math.sqrt(i) + p.c1_b
        self._den = self.c0 + self.c1
        r = i / d.saturation_current_a
        self._tau_c = (d.inductance_h + d.saturable_inductance_h / (1.0 + r * r)) / d.resistance_ohm

    def set_command(self, volts: float) -> None:
        """Hold a command on the current driver, V (its output is limited to ±max current)."""
        d = self.driver
        i_cmd = volts * d.gain_a_per_v
        if i_cmd > d.max_current_a:
            i_cmd = d.max_current_a
        elif i_cmd < -d.max_current_a:
            i_cmd = -d.max_current_a
        self.command_v = float(volts)
        self._i_cmd = i_cmd

    # ----------------------------------------------------------------- model
    def force(self, x: float, v: float) -> float:
        """Damper force for stroke ``x`` (m) and velocity ``v`` (m/s) in the current state, N."""
        return (self.c1 * (self.alpha * self.z + self.c0 * v + self._k0 * self.u) / self._den
                + self._k1 * (x - self._x0))

    def advance(self, v0: float, v1: float, h: float) -> None:
        """Move ``z``, ``u`` and the currents over a step of ``h`` seconds.

        Parameters
        ----------
        v0, v1 : float
            Stroke velocity at the start and at the end of the step, m/s
            (linear in between).
        h : float
            Step, s.
        """
        vbar = 0.5 * (v0 + v1)
        a, beta, gamma = self._a, self._beta, self._gamma
        alpha, den, c1, k0 = self.alpha, self._den, self.c1, self._k0
        z0, u0 = self.z, self.u
        du_p = h * (c1 * vbar - alpha * z0 - k0 * u0) / den
        if self._exact:
            r, k = self._r_load, self._k_load
            if z0 * du_p >= 0.0:                       # loading branch, inlined
                q = z0 / r
                q = _EDGE if q > _EDGE else (-_EDGE if q < -_EDGE else q)
                z_p = r * math.tanh(k * du_p + math.atanh(q))
            else:
                z_p = bouc_wen_increment(z0, du_p, a, beta, gamma)
            du = h * (c1 * vbar - alpha * 0.5 * (z0 + z_p) - k0 * (u0 + 0.5 * du_p)) / den
            if z0 * du >= 0.0:
                q = z0 / r
                q = _EDGE if q > _EDGE else (-_EDGE if q < -_EDGE else q)
                self.z = r * math.tanh(k * du + math.atanh(q))
            else:
                self.z = bouc_wen_increment(z0, du, a, beta, gamma)
        else:
            z_p = _bouc_wen_rk4(z0, du_p, self.params)
            du = h * (c1 * vbar - alpha * 0.5 * (z0 + z_p) - k0 * (u0 + 0.5 * du_p)) / den
            self.z = _bouc_wen_rk4(z0, du, self.params)
        self.u = u0 + du
        u = self._i_cmd
        if self.current != u or self.driver_current != u:
            self._advance_current(h)
            self._refresh()

    def _advance_current(self, h: float) -> None:
        """Exact update of the two lags in series with the command held (coil τ frozen)."""
        if h != self._decay_h:
            self._decay_h = h
            self._ed = math.exp(-h / self._tau_d)
        td, tc, ed = self._tau_d, self._tau_c, self._ed
        u = self._i_cmd
        p0, i0 = self.driver_current, self.current
        if abs(p0 - u) < 1e-12 and abs(i0 - u) < 1e-12:
            self.driver_current = self.current = u      # settled
            return
        ec = math.exp(-h / tc)
        self.driver_current = u + (p0 - u) * ed
        if abs(td - tc) > 1e-9 * td:
            self.current = u + (i0 - u) * ec + (p0 - u) * td / (td - tc) * (ed - ec)
        else:
            self.current = u + (i0 - u) * ec + (p0 - u) * (h / td) * ec

    def internal_velocity(self, v: float) -> float:
        """``ẏ`` for a stroke velocity ``v`` in the current state, m/s."""
        return (self.alpha * self.z + self.c0 * v + self._k0 * self.u) / self._den


def simulate_prescribed(damper: MRDamper, t: np.ndarray, x: np.ndarray, v: np.ndarray,
                        command_v=0.0, substeps: int = 1):
    """Drive a damper through a prescribed stroke history; return its force and current.

    Parameters
    ----------
    damper : MRDamper
        The damper, in the state it starts from (call ``reset`` first for rest).
    t : ndarray, shape (n,)
        Sample times, s (uniform).
    x, v : ndarray, shape (n,)
        Stroke (m) and stroke velocity (m/s) at the samples.
    command_v : float or ndarray, shape (n,)
        Driver command, V, held from each sample to the next.
    substeps : int
        Damper steps per sample interval (velocity interpolated linearly).

    Returns
    -------
    force : ndarray, shape (n,)
        Damper force at the samples, N.
    current : ndarray, shape (n,)
        Coil current at the samples, A.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    v = np.asarray(v, float)
    n = t.size
    cmd = np.broadcast_to(np.asarray(command_v, float), (n,))
    if x.shape != (n,) or v.shape != (n,):
        raise InputError(f"x and v must have the shape of t ({n},), found {x.shape} and {v.shape}")
    if n < 2:
        raise InputError("need at least two samples")
    h = (t[1] - t[0]) / substeps
    force = np.zeros(n)
    current = np.zeros(n)
    force[0] = damper.force(x[0], v[0])
    current[0] = damper.current
    for k in range(n - 1):
        damper.set_command(cmd[k])
        for s in range(substeps):
            va = v[k] + (v[k + 1] - v[k]) * s / substeps
            vb = v[k] + (v[k + 1] - v[k]) * (s + 1) / substeps
            damper.advance(va, vb, h)
        force[k + 1] = damper.force(x[k + 1], v[k + 1])
        current[k + 1] = damper.current
    return force, current
