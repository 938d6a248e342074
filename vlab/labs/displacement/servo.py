"""A displacement channel's servo model: the servo-controller, the D/A converter and the servo-valve.

Each channel of a displacement lab is one of two servo models, chosen by
``[[channel]] servo``:

``proportional`` (the default)
    ``u = k_p (x_c − x_m)`` on the LVDT, clipped to the valve's range, a
    first-order servo-valve (:class:`~vlab.loading.hydraulics.ServoValve`,
    time constant ``valve_time_constant``) whose flow feeds the file's oil
    column (orifice law).
``benchmark``
    The servo-hydraulic plant of the vRTHS benchmark (Maghareh, Silva & Dyke
    2018; Silva et al. 2020): ``u = K_p (gain·x_c − x_m)``, saturated to the
    D/A range ``dac_limit_v`` and quantised to its ``dac_bits``; a
    second-order spool ``ẍ_v + β1 ẋ_v + β2 x_v = β2 u/u_max`` stepped exactly
    over the control step (:class:`BenchmarkServoValve`); flow
    ``v_max·x̄_v − (a3/a2)·F`` into the oil column (``x̄_v`` the spool's mean
    over the step; ``a3`` the leakage pole). ``K_p = a1β0·u_max/(a2·v_max·β2)``
    (:func:`benchmark_gain`) maps the published ``Gs = a1β0/(s² + β1 s + β2)``
    onto the valve: the plant is the benchmark's ``G(s)`` for the linear flow
    law.

The arithmetic of one step is the kernel :func:`servo_step`, the same for the
plain loop and the compiled blocks; a channel's parameters are one row of
:data:`SERVO_ROW` numbers (:func:`servo_row`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg

from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow

__all__ = ["SERVO_MODELS", "SERVO_ROW", "BenchmarkServoValve", "benchmark_gain", "benchmark_plant_tf",
           "benchmark_valve_rate", "servo_row", "servo_step"]

#: the servo models of a channel (``[[channel]] servo``), by their code in :data:`SERVO_ROW`
SERVO_MODELS = ("proportional", "benchmark")
#: a channel's servo row: model code, K_p (V/m), reference gain, D/A range (V), D/A step (V; 0: none)
SERVO_ROW = ("model", "kp", "gain", "u_max", "u_step")


def servo_row(model: str, kp: float, gain: float = 1.0, u_max: float = 0.0,
              u_step: float = 0.0) -> np.ndarray:
    """A channel's servo row (:data:`SERVO_ROW`).

    Parameters
    ----------
    model : str
        One of :data:`SERVO_MODELS`.
    kp : float
        Servo-controller gain, V/m.
    gain : float
        Reference gain on the command (``benchmark``), –.
    u_max : float
        D/A range ±, V (``benchmark``; the proportional valve clips to its own range).
    u_step : float
        D/A resolution, V (0: not quantised).
    """
    return np.array([float(SERVO_MODELS.index(model)), kp, gain, u_max, u_step])


def benchmark_gain(a1b0: float, a2: float, b2: float, u_max: float, v_max: float) -> float:
    """The servo-controller gain that makes the valve the benchmark's ``Gs``, V/m.

    ``K_p = a1β0·u_max/(a2·v_max·β2)``.

    Parameters
    ----------
    a1b0 : float
        Servo-valve gain a1·β0, N/(s·m).
    a2 : float
        Oil-column stiffness (natural velocity feedback), N/m.
    b2 : float
        Servo-valve β2, 1/s².
    u_max : float
        D/A range, V.
    v_max : float
        Piston speed at full opening, m/s.
    """
    return a1b0 * u_max / (a2 * v_max * b2)


def benchmark_plant_tf(b: dict, m: float, c: float, k: float):
    """The benchmark's closed form ``G(s)``, command → measured displacement (linear flow law).

    ``gain·feedback(Gs·feedback(Ga·Gest, a2·s), 1)`` with ``Gs = a1β0/(s² + β1 s +
    β2)``, ``Ga = 1/(s + a3)``, ``Gest = 1/(m s² + c s + k)``: all-pole, fifth order.

    Parameters
    ----------
    b : dict
        ``gain, a1b0, a2, a3, b1, b2``.
    m, c, k : float
        The specimen at the channel: kg, N·s/m, N/m.

    Returns
    -------
    control.TransferFunction
    """
    import control as ct
    # den = (s² + β1 s + β2)[(s + a3)(m s² + c s + k) + a2 s] + a1β0
    dv = np.array([1.0, b["b1"], b["b2"]])
    da = np.polymul([1.0, b["a3"]], [m, c, k]) + np.array([0.0, 0.0, b["a2"], 0.0])
    den = np.polyadd(np.polymul(dv, da), [b["a1b0"]])
    return ct.tf([b["gain"] * b["a1b0"]], den)


@njit
def servo_step(row, valve, command: float, measured: float, force: float):
    """One control step of a channel's servo (a kernel): ``(u V, ṡ m/s)``.

    Parameters
    ----------
    row : ndarray
        The channel's :data:`SERVO_ROW`.
    valve : tuple
        The valve's kernel (:class:`~vlab.loading.hydraulics.ServoValve` or
        :class:`BenchmarkServoValve`, by the row's model); its spool is advanced.
    command, measured : float
        Command and LVDT displacement, m.
    force : float
        Oil-column force at the start of the step, N.
    """
    u = row[1] * (row[2] * command - measured)
    if row[0] == 0.0:
        return u, servo_valve_flow(valve, u, force)
    lim = row[3]
    if u > lim:
        u = lim
    elif u < -lim:
        u = -lim
    q = row[4]
    if q > 0.0:
        u = q * (np.rint(u / q) + 0.0)          # round half to even, as Python's round; no −0.0
    return u, benchmark_valve_rate(valve, u, force)


class BenchmarkServoValve:
    """Second-order servo-valve spool and its flow, stepped once per control step.

    ``ẍ_v + β1 ẋ_v + β2 x_v = β2·u/u_max`` (spool normalised to ±1 at
    ``u = ±u_max``), solved exactly over the step with ``u`` held (zero-order
    hold, matrix exponential computed once). :meth:`rate` returns ``ṡ`` for
    the step: ``v_max·x̄_v`` (times ``√(1 − sign(x̄_v)·P_L/P_s)`` with the
    orifice law) ``− (a3/a2)·F``, ``x̄_v`` the spool's mean over the step.
    The arithmetic is the kernel :func:`benchmark_valve_rate`; :attr:`kernel`
    is what it takes (coefficients and the spool state, in arrays).

    Parameters
    ----------
    b1, b2 : float
        Spool denominator ``s² + β1 s + β2``, 1/s and 1/s².
    leak : float
        ``a3/a2``, m/(s·N): the oil column's leakage.
    dt : float
        Control step, s.
    u_max : float
        Command giving full spool opening, V (the D/A range).
    v_max : float
        Piston speed at full opening and no load, m/s.
    force_capacity : float
        ``A·P_s``, N (orifice law).
    orifice : bool
        Use the pressure-drop flow law.
    """

    def __init__(self, b1: float, b2: float, leak: float, dt: float, u_max: float, v_max: float,
                 force_capacity: float, orifice: bool = False):
        a = np.zeros((4, 4))
        a[0, 1] = 1.0
        a[1, 0], a[1, 1], a[1, 3] = -b2, -b1, b2 / u_max
        a[2, 0] = 1.0
        e = linalg.expm(a * dt)
        self.v_max = float(v_max)
        self.leak = float(leak)
        self.inv_cap = 1.0 / float(force_capacity)
        self.orifice = bool(orifice)
        # [transition p00 p01 p10 p11, input g0 g1, step mean m0 m1 m2, v_max, a3/a2, 1/(A·P_s),
        #  orifice law (1) or linear (0)]
        self._coef = np.array([e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 3], e[1, 3],
                               e[2, 0] / dt, e[2, 1] / dt, e[2, 3] / dt, self.v_max, self.leak,
                               self.inv_cap, 1.0 if self.orifice else 0.0], dtype=float)
        #: spool position (element 0, for the watchdogs) and its rate, 1/s
        self.spool_state = self._state = np.zeros(2)
        #: what :func:`benchmark_valve_rate` takes
        self.kernel = (self._coef, self._state)

    @property
    def x(self) -> float:
        """Spool position, fraction of full opening."""
        return float(self._state[0])

    @x.setter
    def x(self, value: float) -> None:
        self._state[0] = value

    @property
    def xd(self) -> float:
        """Spool velocity, fraction of full opening per s."""
        return float(self._state[1])

    @xd.setter
    def xd(self, value: float) -> None:
        self._state[1] = value

    def reset(self) -> None:
        """Spool centred, at rest."""
        self._state[:] = 0.0

    def rate(self, u: float, force: float) -> float:
        """Advance the spool over one step under ``u`` (V); return ``ṡ`` for the step, m/s.

        Parameters
        ----------
        u : float
            D/A output held over the step, V.
        force : float
            Oil-column force at the start of the step, N.
        """
        return benchmark_valve_rate(self.kernel, float(u), float(force))


@njit
def benchmark_valve_rate(valve, u: float, force: float) -> float:
    """:meth:`BenchmarkServoValve.rate` (a kernel): the spool over one step, then the flow.

    Parameters
    ----------
    valve : tuple
        :attr:`BenchmarkServoValve.kernel`; its spool state is advanced.
    u : float
        D/A output held over the step, V.
    force : float
        Oil-column force at the start of the step, N.

    Returns
    -------
    float
        ``ṡ`` for the step, m/s.
    """
    c, state = valve
    x, xd = state[0], state[1]
    mean = c[6] * x + c[7] * xd + c[8] * u
    state[0] = c[0] * x + c[1] * xd + c[4] * u
    state[1] = c[2] * x + c[3] * xd + c[5] * u
    q = c[9] * mean
    if c[12] != 0.0:
        r = force * c[11]
        drop = 1.0 - (r if mean >= 0.0 else -r)
        q *= math.sqrt(drop) if drop > 0.0 else 0.0
    return q - c[10] * force
