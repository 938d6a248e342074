r"""Dynamic force control through a series spring with displacement feedback (seed 000).

The actuator is under displacement control and pushes on the specimen through
a soft spring ``k_s`` (series elasticity); the force is ``f = k_s (x_p − x_s)``
with ``x_p`` the piston and ``x_s`` the specimen's point of attachment. To
apply ``f_c`` the piston is commanded to the desired spring deformation plus
the measured specimen displacement (the "structure displacement feedback")::

    x_c = x_s,meas + f_c / k_s

and a P loop with velocity feed-forward drives the piston,
``u = K_d (x_c − x_p) + κ_ff ẋ_c/g_v`` with ``K_d = ω_d/g_v``. For the spool lag
``τ_v`` and a kinematic piston (``ẋ_p = g_v U x_v``)::

    x_p/x_c = f/f_c = (κ_ff s + ω_d) / (τ_v s² + s + ω_d)      (still specimen)

so ``f`` follows ``f_c`` with that (lag-free for ``κ_ff = 1``) response, and
the error from the specimen's own motion is ``k_s (x_p/x_c − 1) x_s`` —
through the *soft* ``k_s`` instead of the oil column ``k_h`` of a force loop,
which is what makes series elasticity forgiving of control–structure
interaction. Details of the discrete implementation:

* the P term acts on ``x_c(n+1) − x_p(n)``, a command one step ahead of the
  measurement, which by itself feeds forward ``ω_d Δt`` of the velocity; the
  explicit gain is ``(κ_ff − ω_d Δt)/g_v`` so that the total is ``κ_ff`` (an
  excess makes the force lead);
* ``valve_lead``: the feed-forward also carries ``τ_v ẍ_s`` from the
  specimen's accelerometer (the part of ``τ_v ẍ_c`` measured without
  differentiating noisy signals), which flattens the ``1 + τ_v ω²/ω_d`` rise
  of the gain for the specimen's motion;
* the velocity fed forward differentiates the command, whose noise (the
  LVDTs', and the force target's divided by the soft ``k_s``) over ``Δt``
  would shake the piston and ring the ram on its oil column; it is taken
  from the command low-passed (second-order Butterworth at
  ``feedforward_filter_hz``). Its delay ``τ_f`` leaves the piston behind by
  ``κ_ff τ_f ẍ_c/ω_d``: for the specimen's motion a force error
  ``k_s κ_ff τ_f/ω_d·ẍ_s``, an apparent mass of a fraction of a kilogram;
* ``extrapolate`` (off by default) predicts ``x_s`` one step ahead,
  ``2 x_s(n) − x_s(n−1)``; with the feed-forward already lag-free it makes
  the force lead;
* differential-pressure feedback (optional): ``u −= K_dp·HP(f_oil)`` acts as
  a leak across the piston and damps an oil-column mode the loop can reach;
  the ram's own mode on its oil column (``√(k_h/m_ram)``, some 180 Hz in
  ub-3story) is beyond a 1 kHz loop — one step of measurement delay and the
  spool lag turn that feedback past 90° of phase there.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from vlab.controllers.effective_force import valve_velocity_gain
from vlab.controllers.linear import DigitalFilter, filter_step
from vlab.errors import InputError
from vlab.jit import njit
from vlab.loading.hydraulics import HydraulicActuatorSpec

__all__ = ["SeriesSpringForceControl", "series_spring_step"]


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
        ``κ_ff``, total fraction of the command velocity fed forward, the P
        term's share ``ω_d Δt`` included (0 … 1.5).
    extrapolate : bool
        Extrapolate the specimen displacement one step ahead.
    valve_lead : bool
        Feed ``τ_v`` times the specimen's measured acceleration forward too.
    feedforward_filter_hz : float or None
        Corner of the low-pass on the displacement whose difference is fed
        forward, Hz (None: unfiltered).
    dp_gain : float
        ``K_dp``, V per N of oil-column force (0: none).
    dp_highpass_hz : float
        Corner of the high-pass on the oil-column force, Hz.

    Raises
    ------
    InputError
        For a non-positive stiffness, bandwidth or step.
    """

    def __init__(self, spec: HydraulicActuatorSpec, dt: float, spring_stiffness: float,
                 bandwidth_hz: float, velocity_feedforward: float = 1.0,
                 extrapolate: bool = False, valve_lead: bool = True,
                 feedforward_filter_hz: float | None = 100.0, dp_gain: float = 0.0,
                 dp_highpass_hz: float = 30.0):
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
        self.kff = (float(velocity_feedforward) - self.omega * self.dt) / self.g_v
        self.kappa_ff = float(velocity_feedforward)
        self.extrapolate = bool(extrapolate)
        self.k_acc = (spec.valve_time_constant_s * float(velocity_feedforward) / self.g_v
                      if valve_lead else 0.0)
        self.ff_filter_hz = feedforward_filter_hz
        self.k_dp = float(dp_gain)
        wh = 2.0 * math.pi * float(dp_highpass_hz)
        self._hp = DigitalFilter.from_tf(ct.tf([1.0, 0.0], [1.0, wh]), self.dt)
        self._lp = None
        if feedforward_filter_hz:
            w = 2.0 * math.pi * float(feedforward_filter_hz)
            self._lp = DigitalFilter.from_tf(ct.tf([w * w], [1.0, math.sqrt(2.0) * w, w * w]),
                                             self.dt)
        # [k_s, K_d, explicit feed-forward gain, Δt, K_acc, K_dp, extrapolate, low-pass on]
        coef = np.array([self.k_s, self.kd, self.kff, self.dt, self.k_acc, self.k_dp,
                         float(self.extrapolate), float(self._lp is not None)])
        # [previous filtered command, its presence, previous specimen displacement, its
        #  presence, the last command x_c]
        self._state = np.zeros(5)
        lp = self._lp if self._lp is not None else DigitalFilter.gain_only(1.0)
        #: what :func:`series_spring_step` takes
        self.kernel = (coef, self._state, lp.kernel, self._hp.kernel)
        self.reset()

    @property
    def x_command(self) -> float:
        """The last piston displacement command ``x_c``, m."""
        return float(self._state[4])

    def reset(self) -> None:
        """Forget the previous command."""
        self._state[:] = 0.0
        if self._lp is not None:
            self._lp.reset()
        self._hp.reset()

    def closed_loop_tf(self) -> ct.TransferFunction:
        """``x_p/x_c = f/f_c`` for a still specimen, ``(κ_ff s F(s) + ω_d)/(τ_v s² + s + ω_d)``.

        ``F`` is the feed-forward's low-pass (1 without it).
        """
        tau = self.spec.valve_time_constant_s
        if not self.ff_filter_hz:
            return ct.tf([self.kappa_ff, self.omega], [tau, 1.0, self.omega])
        w = 2.0 * math.pi * float(self.ff_filter_hz)
        lp_den = [1.0, math.sqrt(2.0) * w, w * w]
        num = np.polyadd([self.kappa_ff * w * w, 0.0], self.omega * np.array(lp_den))
        return ct.tf(num, np.polymul([tau, 1.0, self.omega], lp_den))

    def step(self, f_command: float, x_specimen: float, x_piston: float,
             acceleration: float = 0.0, f_oil: float = 0.0) -> float:
        """Valve command, V.

        Parameters
        ----------
        f_command : float
            Force wanted, N.
        x_specimen : float
            Measured displacement of the attachment point (same frame as the piston), m.
        x_piston : float
            Measured piston displacement, m.
        acceleration : float
            Measured acceleration of the attachment point, m/s² (``valve_lead``).
        f_oil : float
            Measured oil-column force (differential pressure × area), N.
        """
        return series_spring_step(self.kernel, f_command, x_specimen, x_piston, acceleration,
                                  f_oil)


@njit
def series_spring_step(control, f_command: float, x_specimen: float, x_piston: float,
                       acceleration: float, f_oil: float) -> float:
    """One step of :class:`SeriesSpringForceControl` (a kernel): the valve command, V.

    Parameters
    ----------
    control : tuple
        :attr:`SeriesSpringForceControl.kernel`; its state and filters are advanced.
    f_command : float
        Force wanted, N.
    x_specimen : float
        Measured displacement of the attachment point, m.
    x_piston : float
        Measured piston displacement, m.
    acceleration : float
        Measured acceleration of the attachment point, m/s².
    f_oil : float
        Measured oil-column force, N.
    """
    c, state, lp, hp = control
    k_s, kd, kff, dt, k_acc, k_dp = c[0], c[1], c[2], c[3], c[4], c[5]
    xs = x_specimen
    if c[6] != 0.0 and state[3] != 0.0:         # extrapolate, once a sample is known
        xs = 2.0 * x_specimen - state[2]
    state[2] = x_specimen
    state[3] = 1.0
    xc = xs + f_command / k_s
    state[4] = xc
    if c[7] != 0.0:               # (the specimen starts at rest: zero initial state)
        xf = filter_step(lp, xc)
    else:
        xf = xc
    xp = state[0] if state[1] != 0.0 else xf
    state[0] = xf
    state[1] = 1.0
    u = kd * (xc - x_piston) + kff * (xf - xp) / dt + k_acc * acceleration
    if k_dp != 0.0:
        u -= k_dp * filter_step(hp, f_oil)
    return u
