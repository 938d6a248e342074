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
from vlab.jit import njit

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


# ------------------------------------------------------------------ kernels
# Plain functions on floats and the damper's state/constant arrays, compiled by
# vlab.jit (numba) when available: the same source serves MRDamper's methods
# and the compiled substep loop of Lehigh's frame (vlab.devices.damper_frame).

# state vector of one damper (MRDamper.state)
Z, U, CURRENT, DRIVER_CURRENT, COMMAND_V, I_CMD = 0, 1, 2, 3, 4, 5
ALPHA, C0, C1, DEN, TAU_C, I_REFRESHED, DECAY_H, E_DRIVER = 6, 7, 8, 9, 10, 11, 12, 13
N_STATE = 14

# constant vector of one damper (MRDamper.const)
(K_A, K_BETA, K_GAMMA, K_R_LOAD, K_K_LOAD, K_K0, K_K1, K_X0, K_TAU_D, K_EXACT, K_N,
 K_ALPHA_A, K_ALPHA_B, K_ALPHA_C, K_ALPHA_D, K_C0_A, K_C0_B, K_C0_C, K_C0_D, K_C1_A, K_C1_B,
 K_L0, K_LS, K_I_SAT, K_R_COIL, K_GAIN, K_I_MAX) = range(27)
N_CONST = 27


@njit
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


@njit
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


@njit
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


@njit
def _dz_du(z: float, sg: float, a: float, beta: float, gamma: float, n: float) -> float:
    az = abs(z)
    return a - gamma * sg * z * az ** (n - 1.0) - beta * az ** n


@njit
def _bouc_wen_rk4(z: float, du: float, c: np.ndarray) -> float:
    """``dz/du`` for a general exponent n, by RK4 sub-steps small against the relaxation length."""
    n, a, beta, gamma = c[K_N], c[K_A], c[K_BETA], c[K_GAMMA]
    relax = a ** (1.0 - 1.0 / n) * (beta + abs(gamma)) ** (1.0 / n) * n
    m = max(1, int(math.ceil(abs(du) * relax / 0.2)))
    h = du / m
    sg = 1.0 if du > 0 else -1.0
    for _ in range(m):
        k1 = _dz_du(z, sg, a, beta, gamma, n)
        k2 = _dz_du(z + 0.5 * h * k1, sg, a, beta, gamma, n)
        k3 = _dz_du(z + 0.5 * h * k2, sg, a, beta, gamma, n)
        k4 = _dz_du(z + h * k3, sg, a, beta, gamma, n)
        z += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    return z


@njit
def damper_refresh(s: np.ndarray, c: np.ndarray) -> None:
    """Current-dependent parameters at the present coil current (skipped if it has not moved)."""
    i = abs(s[CURRENT])
    if abs(i - s[I_REFRESHED]) <= 1e-9:
        return
    s[I_REFRESHED] = i
    s[ALPHA] = c[K_ALPHA_A] * math.exp(c[K_ALPHA_B] * i) + c[K_ALPHA_C] * math.exp(c[K_ALPHA_D] * i)
    s[C0] = c[K_C0_A] * math.exp(c[K_C0_B] * i) + c[K_C0_C] * math.exp(c[K_C0_D] * i)
    s[C1] = c[K_C1_A] * math.sqrt(i) + c[K_C1_B]
    s[DEN] = s[C0] + s[C1]
    r = i / c[K_I_SAT]
    s[TAU_C] = (c[K_L0] + c[K_LS] / (1.0 + r * r)) / c[K_R_COIL]


@njit
def damper_force(s: np.ndarray, c: np.ndarray, x: float, v: float) -> float:
    """Damper force for stroke ``x`` (m) and velocity ``v`` (m/s) in state ``s``, N."""
    return (s[C1] * (s[ALPHA] * s[Z] + s[C0] * v + c[K_K0] * s[U]) / s[DEN]
            + c[K_K1] * (x - c[K_X0]))


@njit
def _advance_current(s: np.ndarray, c: np.ndarray, h: float) -> None:
    """Exact update of the two lags in series with the command held (coil τ frozen)."""
    td = c[K_TAU_D]
    if h != s[DECAY_H]:
        s[DECAY_H] = h
        s[E_DRIVER] = math.exp(-h / td)
    tc, ed = s[TAU_C], s[E_DRIVER]
    u = s[I_CMD]
    p0, i0 = s[DRIVER_CURRENT], s[CURRENT]
    if abs(p0 - u) < 1e-12 and abs(i0 - u) < 1e-12:
        s[DRIVER_CURRENT] = u      # settled
        s[CURRENT] = u
        return
    ec = math.exp(-h / tc)
    s[DRIVER_CURRENT] = u + (p0 - u) * ed
    if abs(td - tc) > 1e-9 * td:
        s[CURRENT] = u + (i0 - u) * ec + (p0 - u) * td / (td - tc) * (ed - ec)
    else:
        s[CURRENT] = u + (i0 - u) * ec + (p0 - u) * (h / td) * ec


@njit
def damper_advance(s: np.ndarray, c: np.ndarray, v0: float, v1: float, h: float) -> None:
    """Move ``z``, ``u`` and the currents of state ``s`` over a step of ``h`` seconds.

    Parameters
    ----------
    s, c : ndarray
        The damper's state and constants (:attr:`MRDamper.state`, :attr:`MRDamper.const`).
    v0, v1 : float
        Stroke velocity at the start and at the end of the step, m/s (linear in between).
    h : float
        Step, s.
    """
    vbar = 0.5 * (v0 + v1)
    a, beta, gamma = c[K_A], c[K_BETA], c[K_GAMMA]
    alpha, den, c1, k0 = s[ALPHA], s[DEN], s[C1], c[K_K0]
    z0, u0 = s[Z], s[U]
    du_p = h * (c1 * vbar - alpha * z0 - k0 * u0) / den
    if c[K_EXACT] != 0.0:
        r, k = c[K_R_LOAD], c[K_K_LOAD]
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
            s[Z] = r * math.tanh(k * du + math.atanh(q))
        else:
            s[Z] = bouc_wen_increment(z0, du, a, beta, gamma)
    else:
        z_p = _bouc_wen_rk4(z0, du_p, c)
        du = h * (c1 * vbar - alpha * 0.5 * (z0 + z_p) - k0 * (u0 + 0.5 * du_p)) / den
        s[Z] = _bouc_wen_rk4(z0, du, c)
    s[U] = u0 + du
    u = s[I_CMD]
    if s[CURRENT] != u or s[DRIVER_CURRENT] != u:
        _advance_current(s, c, h)
        damper_refresh(s, c)


@njit
def damper_set_command(s: np.ndarray, c: np.ndarray, volts: float) -> None:
    """Hold a command on the current driver of state ``s``, V (output limited to ±max current).

    Parameters
    ----------
    s, c : ndarray
        The damper's state and constants (:attr:`MRDamper.state`, :attr:`MRDamper.const`).
    volts : float
        Command, V.
    """
    i_cmd = volts * c[K_GAIN]
    if i_cmd > c[K_I_MAX]:
        i_cmd = c[K_I_MAX]
    elif i_cmd < -c[K_I_MAX]:
        i_cmd = -c[K_I_MAX]
    s[COMMAND_V] = volts
    s[I_CMD] = i_cmd


def _state_property(index: int, doc: str) -> property:
    def get(self):
        return float(self.state[index])

    def put(self, value):
        self.state[index] = value
    return property(get, put, doc=doc)


class MRDamper:
    """State and force of one MR damper with its current driver and coil.

    The caller gives the stroke ``x`` (relative displacement of the damper's
    two ends, m) and its velocity; :meth:`force` returns the damper force
    (N, positive in the direction of positive stroke: it resists a positive
    velocity), :meth:`advance` moves the internal states over a step. The
    state lives in one array (:attr:`state`) that the compiled kernels
    (:func:`damper_force`, :func:`damper_advance`) update in place.

    Parameters
    ----------
    params : SpencerParameters, optional
        Model parameters (default: the seed's).
    driver : CurrentDriver, optional
        Current driver and coil (default: the documented choice).

    Attributes
    ----------
    state : ndarray, shape (N_STATE,)
        ``z``, ``u``, currents, command and the current-dependent parameters.
    const : ndarray, shape (N_CONST,)
        The parameters, in the layout the kernels read.
    """

    z = _state_property(Z, "Bouc–Wen variable.")
    u = _state_property(U, "Internal stroke ``x − y``, m.")
    current = _state_property(CURRENT, "Coil current i, A.")
    driver_current = _state_property(DRIVER_CURRENT, "PWM driver output I_PWM, A.")
    command_v = _state_property(COMMAND_V, "Command held on the driver, V.")
    alpha = _state_property(ALPHA, "α at the present current, N.")
    c0 = _state_property(C0, "c0 at the present current, N·s/m.")
    c1 = _state_property(C1, "c1 at the present current, N·s/m.")

    def __init__(self, params: SpencerParameters | None = None,
                 driver: CurrentDriver | None = None) -> None:
        self.params = params if params is not None else SpencerParameters()
        self.driver = driver if driver is not None else CurrentDriver()
        p, d = self.params, self.driver
        c = np.zeros(N_CONST)
        c[K_A], c[K_BETA], c[K_GAMMA], c[K_N] = p.a, p.beta, p.gamma, p.n
        # loading branch b = β + γ > 0: z = r·tanh(k·s + atanh(z/r))
        c[K_R_LOAD] = math.sqrt(p.a / (p.beta + p.gamma))
        c[K_K_LOAD] = math.sqrt(p.a * (p.beta + p.gamma))
        c[K_K0], c[K_K1], c[K_X0] = p.k0, p.k1, p.x0
        c[K_EXACT] = 1.0 if p.n == 2.0 else 0.0
        c[K_ALPHA_A], c[K_ALPHA_B], c[K_ALPHA_C], c[K_ALPHA_D] = p.alpha_a, p.alpha_b, p.alpha_c, p.alpha_d
        c[K_C0_A], c[K_C0_B], c[K_C0_C], c[K_C0_D] = p.c0_a, p.c0_b, p.c0_c, p.c0_d
        c[K_C1_A], c[K_C1_B] = p.c1_a, p.c1_b
        c[K_TAU_D], c[K_GAIN], c[K_I_MAX] = d.time_constant_s, d.gain_a_per_v, d.max_current_a
        c[K_L0], c[K_LS], c[K_I_SAT], c[K_R_COIL] = (d.inductance_h, d.saturable_inductance_h,
                                                     d.saturation_current_a, d.resistance_ohm)
        self.const = c
        self.state = np.zeros(N_STATE)
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """At rest: no hysteretic force, no current, internal stroke zero."""
        s = self.state
        s[:] = 0.0
        s[I_REFRESHED] = -1.0
        s[DECAY_H] = -1.0
        damper_refresh(s, self.const)

    def bind_state(self, row: np.ndarray) -> None:
        """Keep the state in ``row`` from now on (a row of a frame's state matrix), values kept.

        Parameters
        ----------
        row : ndarray, shape (N_STATE,)
            A writable view the state is copied into and then lives in.
        """
        row[:] = self.state
        self.state = row

    def get_state(self) -> np.ndarray:
        """A copy of the complete state, for :meth:`set_state`."""
        return self.state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state saved by :meth:`get_state`."""
        self.state[:] = state

    def refresh(self) -> None:
        """Recompute α, c0, c1 and the coil time constant after :attr:`current` was set by hand."""
        damper_refresh(self.state, self.const)

    def set_command(self, volts: float) -> None:
        """Hold a command on the current driver, V (its output is limited to ±max current)."""
        damper_set_command(self.state, self.const, volts)

    # ----------------------------------------------------------------- model
    def force(self, x: float, v: float) -> float:
        """Damper force for stroke ``x`` (m) and velocity ``v`` (m/s) in the current state, N."""
        return damper_force(self.state, self.const, x, v)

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
        damper_advance(self.state, self.const, v0, v1, h)

    def internal_velocity(self, v: float) -> float:
        """``ẏ`` for a stroke velocity ``v`` in the current state, m/s."""
        s = self.state
        return (s[ALPHA] * s[Z] + s[C0] * v + self.const[K_K0] * s[U]) / s[DEN]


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
