"""Smith predictor in outer-loop form around the loading system.

With a model ``G0(s) e^{−sτ̂}`` of the channel (``G0`` delay-free), a controller
``C`` designed for ``G0`` alone, and

    C_SP = C / (1 + C G0 (1 − e^{−sτ̂})),

the loop target → measurement is ``C G0 e^{−sτ} / (1 + C G0)`` when the model is
exact: the delay leaves the characteristic equation but not the output. The
predictor therefore removes the *lag* part of the channel's delay (the slow
dynamics that the fast delay-free loop ``C G0`` overrides), not a pure transport
delay (METHODS.md, "Smith predictor"; seed 000, "Time Delay Compensation –
Smith's Predictor").
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.model_based import dc_group_delay
from vlab.errors import InputError

__all__ = ["SmithPredictor", "split_delay"]


def split_delay(plant: PlantModel, split_hz: float = 20.0,
                lag_s: float | None = None) -> tuple[float, float, float]:
    """Split the channel into a first-order lag ``G0 = K/(1 + T s)`` and a delay ``τ̂``.

    With ``plant.tf``: the poles slower than ``split_hz`` form ``G0`` (``T`` their
    low-frequency delay, ``K`` the static gain of ``plant.tf``); the faster poles,
    all zeros (a Padé delay's among them) and the part of ``plant.delay_s`` that
    ``plant.tf`` does not contain make ``τ̂`` (their low-frequency group delay).
    Without ``plant.tf``: ``K = 1``, ``T = lag_s`` (default half of
    ``plant.delay_s``) and ``τ̂ = plant.delay_s − T``.

    Parameters
    ----------
    plant : PlantModel
        The channel.
    split_hz : float, optional
        Poles with ``|p|/2π`` below this are the delay-free part, Hz.
    lag_s : float or None, optional
        Time constant ``T`` when ``plant.tf`` is None, s.

    Returns
    -------
    (K, T, tau_hat) : tuple of float
        Static gain (channel units per command unit), time constant (s), delay (s).
    """
    delay = float(plant.delay_s)
    if plant.tf is None:
        lag = 0.5 * delay if lag_s is None else float(lag_s)
        lag = min(max(lag, 0.0), delay) if delay > 0 else max(lag, 0.0)
        return 1.0, lag, max(0.0, delay - lag)
    tf = plant.transfer_function()
    w_split = 2.0 * math.pi * split_hz
    lag = 0.0
    fast = 0.0
    for p in np.atleast_1d(tf.poles()):
        if abs(p) < 1e-12:
            raise InputError("smith compensator: plant.tf has a pole at s = 0; the channel "
                             "model must have a finite static gain")
        if np.real(p) >= 0:
            raise InputError(f"smith compensator: plant.tf has an unstable pole {p!r}")
        if abs(p) < w_split:
            lag -= float(np.real(1.0 / p))
        else:
            fast -= float(np.real(1.0 / p))
    for z in np.atleast_1d(tf.zeros()):
        if abs(z) > 1e-12 and np.isfinite(z):
            fast += float(np.real(1.0 / z))
    extra = max(0.0, delay - dc_group_delay(tf))
    gain = float(np.real(ct.dcgain(tf)))
    if not gain > 0:
        raise InputError(f"smith compensator: the static gain {gain!r} of plant.tf must be > 0")
    return gain, max(lag, 0.0), max(0.0, fast + extra)


class SmithPredictor(Compensator):
    """Smith predictor, ``C_SP = C/(1 + C G0 (1 − e^{−sτ̂}))``, in outer-loop form.

    Structure (all discrete, stepped by hand): the model ``G0 = K/(1 + T s)``
    (zero-order hold at ``plant.dt``) is driven by the command and gives the
    delay-free prediction ``y0``; a delay line (linear interpolation between
    samples) gives ``y0`` delayed by ``τ̂``. The controller sees

        e(k) = x_t(k) − y0(k−1) − [x_m(k−1) − y0(k−1−τ̂/Δt)],

    i.e. the target minus the delay-free prediction minus the model mismatch,
    and is a PI, ``u = k_p e + Σ k_i Δt e``. By default the PI zero cancels the
    model's pole and the gain places the delay-free closed-loop pole at
    ``bandwidth_hz``, so target → measurement is, for an exact model, a
    first-order lag of ``≈ 1/(2π·bandwidth_hz)`` followed by the delay ``τ̂``.
    The integral term removes static errors even with a wrong model.

    Parameters
    ----------
    bandwidth_hz : float, optional
        Bandwidth of the delay-free loop ``C G0/(1 + C G0)``, Hz (used when
        ``kp``/``ki`` are not given). Higher removes more lag but amplifies the
        command at high frequency by ``≈ T·2π·bandwidth_hz/K``.
    kp : float or None, optional
        Proportional gain of ``C`` (command units per channel unit); with
        ``ki``, overrides the design from ``bandwidth_hz``.
    ki : float or None, optional
        Integral gain of ``C``, 1/s.
    delay_s : float or None, optional
        Model delay ``τ̂``, s. None: from :func:`split_delay`.
    lag_s : float or None, optional
        Time constant of ``G0`` when ``plant.tf`` is None, s (default half of
        ``plant.delay_s``).
    split_hz : float, optional
        Poles of ``plant.tf`` slower than this are ``G0``, faster ones are
        lumped into ``τ̂``, Hz.
    """

    name = "smith"
    summary = "Smith predictor in outer-loop form: PI on the delay-free model G0, model delay tau"

    def __init__(self, bandwidth_hz: float = 25.0, kp: float | None = None,
                 ki: float | None = None, delay_s: float | None = None,
                 lag_s: float | None = None, split_hz: float = 20.0) -> None:
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
            raise InputError(f"smith compensator: bandwidth_hz {bandwidth_hz!r} Hz must be > 0")
        if (kp is None) != (ki is None):
            raise InputError("smith compensator: give both kp and ki (or neither, to design "
                             "them from bandwidth_hz)")
        for label, value in (("kp", kp), ("ki", ki), ("delay_s", delay_s), ("lag_s", lag_s)):
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise InputError(f"smith compensator: {label} {value!r} must be a finite "
                                 "number >= 0")
        if not (math.isfinite(split_hz) and split_hz > 0):
            raise InputError(f"smith compensator: split_hz {split_hz!r} Hz must be > 0")
        self.bandwidth_hz = float(bandwidth_hz)
        self.kp_param = kp
        self.ki_param = ki
        self.delay_param = delay_s
        self.lag_s = lag_s
        self.split_hz = float(split_hz)
        self.gain = 1.0
        self.lag = 0.0
        self.tau_hat = 0.0

    def reset(self, plant: PlantModel) -> None:
        """Split the channel model, discretise ``G0``, design the PI, size the delay line.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt``, ``plant.tf`` and ``plant.delay_s``.
        """
        super().reset(plant)
        dt = plant.dt
        gain, lag, tau = split_delay(plant, self.split_hz, self.lag_s)
        if self.delay_param is not None:
            tau = float(self.delay_param)
        self.gain, self.lag, self.tau_hat = gain, lag, tau
        a = math.exp(-dt / lag) if lag > 0 else 0.0
        b = gain * (1.0 - a)
        self._a, self._b = a, b
        if self.kp_param is None:
            pole = math.exp(-2.0 * math.pi * self.bandwidth_hz * dt)
            g = (1.0 - pole) / b
            self.kp = a * g
            self.ki = g * (1.0 - a) / dt
        else:
            self.kp = float(self.kp_param)
            self.ki = float(self.ki_param)
        steps = tau / dt
        self._d = int(math.floor(steps))
        self._f = steps - self._d
        self._hist = [0.0] * (self._d + 2)    # ring of y0(k−1), y0(k−2), …
        self._head = 0
        self._y0 = 0.0
        self._integral = 0.0
        self._started = False

    def step(self, t: float, target: float, measured: float) -> float:
        """Return the PI output on the Smith error and advance the model.

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : float
            Target due at the end of this step.
        measured : float
            Measurement at the end of the previous step.

        Returns
        -------
        float
            The command.
        """
        hist = self._hist
        n = len(hist)
        if not self._started:
            for j in range(n):
                hist[j] = measured
            self._y0 = measured
            self._integral = measured / self.gain
            self._started = True
        # y0 delayed by τ̂, aligned with the measurement of the previous step
        i0 = self._head - self._d
        if i0 < 0:
            i0 += n
        i1 = i0 - 1 if i0 > 0 else n - 1
        y_delayed = (1.0 - self._f) * hist[i0] + self._f * hist[i1]
        e = target - self._y0 - (measured - y_delayed)
        self._integral += self.ki * self.dt * e
        u = self.kp * e + self._integral
        y0 = self._a * self._y0 + self._b * u
        self._head = self._head + 1 if self._head + 1 < n else 0
        hist[self._head] = y0
        self._y0 = y0
        return u
