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

from vlab.jit import njit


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
        self._state = np.zeros((len(self.sections), 2))
        #: what :func:`filter_step` takes: sections, their states, the gain
        self.kernel = (np.ascontiguousarray(sos), self._state, np.array([self.gain]))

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
        self._state[:] = 0.0

    def step(self, u: float) -> float:
        """Filter one sample (transposed direct form II per section)."""
        return filter_step(self.kernel, u)

    def dc_gain(self) -> float:
        """Static gain of the filter."""
        g = self.gain
        for b0, b1, b2, _a0, a1, a2 in self.sections:
            g *= (b0 + b1 + b2) / (1.0 + a1 + a2)
        return g


@njit
def filter_step(filt, u: float) -> float:
    """One sample through a :class:`DigitalFilter` (a kernel; transposed direct form II).

    Parameters
    ----------
    filt : tuple
        :attr:`DigitalFilter.kernel`; its section states are advanced.
    u : float
        Input sample.
    """
    sos, state, gain = filt
    x = u
    for k in range(sos.shape[0]):
        y = sos[k, 0] * x + state[k, 0]
        state[k, 0] = sos[k, 1] * x - sos[k, 4] * y + state[k, 1]
        state[k, 1] = sos[k, 2] * x - sos[k, 5] * y
        x = y
    return x * gain[0]


@njit
def pid_step(pid, error: float) -> float:
    """One sample of a :class:`PID` (a kernel).

    Parameters
    ----------
    pid : tuple
        :attr:`PID.kernel`; its state is advanced.
    error : float
    """
    c, s = pid
    kp, ki, kd, dt, limit, a = c[0], c[1], c[2], c[3], c[4], c[5]
    s[1] = a * s[1] + (1.0 - a) * (error - s[2]) / dt
    s[2] = error
    i_new = s[0] + ki * error * dt
    u = kp * error + i_new + kd * s[1]
    if -limit < u < limit:
        s[0] = i_new
        return u
    return limit if u > 0 else -limit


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
        self._state = np.zeros(3)      # integrator, filtered derivative, previous error
        #: what :func:`pid_step` takes: [kp, ki, kd, dt, limit, filter pole] and the state
        self.kernel = (np.array([kp, ki, kd, dt, limit, self._a], dtype=float), self._state)

    def reset(self) -> None:
        """Zero the integrator and the derivative filter."""
        self._state[:] = 0.0

    def step(self, error: float) -> float:
        """Return the output for this error sample."""
        return pid_step(self.kernel, error)

    def tf(self) -> ct.TransferFunction:
        """The continuous transfer function this PID approximates (for design checks)."""
        wd = -np.log(self._a) / self.dt
        s = ct.tf("s")
        return self.kp + self.ki / s + self.kd * s * wd / (s + wd)
