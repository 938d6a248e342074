"""Linear SISO controllers and filters, designed with python-control, stepped by hand.

A :class:`DigitalFilter` is a discrete transfer function held as a cascade of
second-order sections (numerically safe for lightly damped poles close to
z = 1 at kHz rates) and stepped with plain floats: about a microsecond per
section, no allocation.
"""

from __future__ import annotations

import control as ct
import numpy as np
from scipy import signal


class DigitalFilter:
    """A discrete SISO transfer function as second-order sections.

    Parameters
    ----------
    sos : ndarray, shape (n, 6)
        Sections ``[b0, b1, b2, 1, a1, a2]`` as in :func:`scipy.signal.sosfilt`.
    gain : float
        Extra gain applied to the output.
    """

    def __init__(self, sos: np.ndarray, gain: float = 1.0):
        sos = np.atleast_2d(np.asarray(sos, float))
        self.sections = [tuple(float(v) for v in row) for row in sos]
        self.gain = float(gain)
        self.reset()

    @classmethod
    def from_tf(cls, tf, dt: float, method: str = "tustin") -> "DigitalFilter":
        """Discretise a continuous python-control model (or take a discrete one).

        Parameters
        ----------
        tf : control.TransferFunction or control.StateSpace
            Proper SISO model; continuous models are discretised at ``dt``.
        dt : float
            Sample interval, s.
        method : str
            ``"tustin"`` (default) or ``"zoh"``, for continuous models.
        """
        sys = ct.tf(tf)
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise ValueError(f"expected a SISO model, found {sys.noutputs}×{sys.ninputs}")
        if sys.isctime():
            sys = ct.c2d(sys, dt, method=method)
        num = np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float)
        den = np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float)
        if len(num) > len(den):
            raise ValueError("the discrete model is not proper (more zeros than poles)")
        if not np.any(num):
            return cls.gain_only(0.0)
        z, p, k = signal.tf2zpk(num, den)
        if len(p) == 0:
            return cls(np.array([[1.0, 0, 0, 1.0, 0, 0]]), gain=float(k))
        return cls(signal.zpk2sos(z, p, k))

    @classmethod
    def gain_only(cls, k: float) -> "DigitalFilter":
        """A static gain."""
        return cls(np.array([[1.0, 0, 0, 1.0, 0, 0]]), gain=k)

    def reset(self) -> None:
        """Zero the internal state."""
        self._state = [[0.0, 0.0] for _ in self.sections]

    def step(self, u: float) -> float:
        """Filter one sample (transposed direct form II per section)."""
        x = u
        for (b0, b1, b2, _a0, a1, a2), s in zip(self.sections, self._state):
            y = b0 * x + s[0]
            s[0] = b1 * x - a1 * y + s[1]
            s[1] = b2 * x - a2 * y
            x = y
        return x * self.gain

    def dc_gain(self) -> float:
        """Static gain of the filter."""
        g = self.gain
        for b0, b1, b2, _a0, a1, a2 in self.sections:
            g *= (b0 + b1 + b2) / (1.0 + a1 + a2)
        return g


class PID:
    """Discrete PID on an error, with a filtered derivative and anti-windup clamp.

    Parameters
    ----------
    kp : float
        Proportional gain (output unit per error unit).
    ki : float
        Integral gain, per s.
    kd : float
        Derivative gain, s.
    dt : float
        Sample interval, s.
    derivative_filter_hz : float
        Corner of the first-order filter on the derivative, Hz.
    limit : float
        Output clamp (±); the integrator stops winding when the output is clamped.
    """

    def __init__(self, kp: float, ki: float, kd: float, dt: float,
                 derivative_filter_hz: float = 100.0, limit: float = np.inf):
        self.kp, self.ki, self.kd, self.dt, self.limit = kp, ki, kd, dt, limit
        a = np.exp(-2 * np.pi * derivative_filter_hz * dt)
        self._a = float(a)
        self.reset()

    def reset(self) -> None:
        """Zero the integrator and the derivative filter."""
        self._i = 0.0
        self._d = 0.0
        self._e_prev = 0.0

    def step(self, error: float) -> float:
        """Return the output for this error sample."""
        self._d = self._a * self._d + (1.0 - self._a) * (error - self._e_prev) / self.dt
        self._e_prev = error
        i_new = self._i + self.ki * error * self.dt
        u = self.kp * error + i_new + self.kd * self._d
        if -self.limit < u < self.limit:
            self._i = i_new
            return u
        return self.limit if u > 0 else -self.limit

    def tf(self) -> ct.TransferFunction:
        """The continuous transfer function this PID approximates (for design checks)."""
        wd = -np.log(self._a) / self.dt
        s = ct.tf("s")
        return self.kp + self.ki / s + self.kd * s * wd / (s + wd)
