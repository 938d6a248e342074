r"""Cross-compensation of the different delays of a shake table and an actuator (seed 000).

In a unified test the table and the actuator load the same specimen and their
loads must arrive together; a table lagging ``τ_T`` and an actuator lagging
``τ_A ≠ τ_T`` apply the two shares of one load out of step (seed 000,
"Compensation Controller for Hybrid Simulation: compensate for different time
delay between shake table and structure actuator"). Two remedies:

``mode="lead"``
    each channel is led by its own delay, so that both arrive at the time
    the computation meant: the predetermined part of the table's reference
    (the ground displacement, known before the test) is read ``τ_T`` ahead;
    the state-dependent parts of both channels are extrapolated ``τ/Δt``
    steps ahead by a least-squares polynomial through the newest ``window``
    targets (:func:`prediction_weights`; a fit over a window amplifies the
    sensor noise carried by the targets much less than the Lagrange
    extrapolation through ``order + 1`` samples);
``mode="align"``
    the faster channel is delayed by ``|τ_T − τ_A|`` (a delay line with
    linear interpolation), so that both lag ``max(τ_T, τ_A)``: synchronous,
    without prediction noise, at the price of a larger common delay.
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError
from vlab.jit import njit

__all__ = ["prediction_weights", "CrossCompensation", "cross_step", "cross_table_step"]


def prediction_weights(order: int, window: int, lead_steps: float) -> np.ndarray:
    """Weights of a least-squares polynomial prediction ``lead_steps`` ahead.

    The polynomial of degree ``order`` fitted (least squares) to the samples
    at nodes ``0, −1, …, −(window−1)`` (newest first) and evaluated at
    ``lead_steps`` is ``Σ w[j] s[j]``.

    Parameters
    ----------
    order : int
        Polynomial degree, ``0 ≤ order < window``.
    window : int
        Number of samples.
    lead_steps : float
        Evaluation point, steps ahead of the newest sample (≥ 0).

    Returns
    -------
    ndarray, shape (window,)
        Exact for every polynomial of degree ≤ ``order``; ``Σ w = 1``.
    """
    if not (isinstance(order, (int, np.integer)) and isinstance(window, (int, np.integer))
            and 0 <= order < window):
        raise InputError(f"prediction: order {order!r} must be an integer in [0, window={window!r})")
    if not (lead_steps >= 0 and math.isfinite(lead_steps)):
        raise InputError(f"prediction: lead {lead_steps!r} steps must be ≥ 0")
    nodes = -np.arange(window, dtype=float)
    V = np.vander(nodes, order + 1, increasing=True)
    v = lead_steps ** np.arange(order + 1)
    return np.linalg.lstsq(V, np.eye(window), rcond=None)[0].T @ v


@njit
def shift_step(buf: np.ndarray, state: np.ndarray, w: np.ndarray, x: float) -> float:
    """Push ``x`` into a ring of past samples; its led or delayed value ``Σ w[j] s[j]`` (a kernel).

    Parameters
    ----------
    buf : ndarray
        The ring (its first push fills it with ``x``).
    state : ndarray
        ``[head, started]``.
    w : ndarray
        Weights, newest sample first.
    x : float
        The new sample.
    """
    n = buf.size
    if state[1] == 0.0:
        buf[:] = x
        state[1] = 1.0
    h = int(state[0]) + 1
    if h >= n:
        h = 0
    state[0] = h
    buf[h] = x
    acc = 0.0
    for j in range(w.size):
        i = h - j
        acc += w[j] * buf[i if i >= 0 else i + n]
    return acc


@njit
def cross_step(kernel, target: float) -> float:
    """:meth:`CrossCompensation.step` (a kernel): the actuator's command."""
    return shift_step(kernel[0], kernel[1], kernel[2], target)


@njit
def cross_table_step(kernel, value: float) -> float:
    """:meth:`CrossCompensation.table_step` (a kernel): the table reference's led part."""
    return shift_step(kernel[3], kernel[4], kernel[5], value)


class CrossCompensation(Compensator):
    """Synchronise the table and the actuator: lead both by their delays, or align them.

    Used as the actuator channel's compensator (``step``); the lab also passes
    the table reference's state-dependent part through :meth:`table_step` and
    reads the predetermined part :attr:`table_lead_s` ahead.

    Parameters
    ----------
    mode : {"lead", "align"}
        See the module docstring.
    order : int
        Degree of the predicting polynomial (``lead``).
    window : int
        Samples of the least-squares fit (``lead``).
    table_delay_s, actuator_delay_s : float or None
        Delays of the two channels, s. None: the actuator's from
        ``plant.delay_s`` at :meth:`reset`; the table's from the attribute
        :attr:`table_delay_s` set by the lab before ``reset`` (0 if unset).
    """

    name = "cross"
    summary = ("cross-compensation of the table's and the actuator's different delays: lead "
               "each by its delay (or delay the faster)")

    def __init__(self, mode: str = "lead", order: int = 2, window: int = 16,
                 table_delay_s: float | None = None, actuator_delay_s: float | None = None):
        if mode not in ("lead", "align"):
            raise InputError(f"cross compensator: mode {mode!r}: expected lead or align")
        self.mode = mode
        self.order = int(order)
        self.window = int(window)
        self.table_delay_s = table_delay_s
        self.actuator_delay_s = actuator_delay_s
        prediction_weights(self.order, self.window, 0.0)  # validate
        self.table_lead_s = 0.0

    def reset(self, plant: PlantModel) -> None:
        """Size the predictors or the delay lines from both channels' delays.

        Parameters
        ----------
        plant : PlantModel
            The actuator channel (``dt``, ``delay_s``).
        """
        super().reset(plant)
        dt = plant.dt
        tau_a = float(plant.delay_s if self.actuator_delay_s is None else self.actuator_delay_s)
        tau_t = float(self.table_delay_s or 0.0)
        if tau_a < 0 or tau_t < 0:
            raise InputError(f"cross compensator: delays {tau_t!r}, {tau_a!r} s must be ≥ 0")
        self.tau_a, self.tau_t = tau_a, tau_t
        if self.mode == "lead":
            self._wa = list(prediction_weights(self.order, self.window, tau_a / dt))
            self._wt = list(prediction_weights(self.order, self.window, tau_t / dt))
            self.table_lead_s = tau_t
            size = self.window
        else:
            da, dtab = max(0.0, tau_t - tau_a) / dt, max(0.0, tau_a - tau_t) / dt
            self._wa = self._delay_weights(da)
            self._wt = self._delay_weights(dtab)
            self.table_lead_s = 0.0
            size = max(len(self._wa), len(self._wt))
        #: what :func:`cross_step` and :func:`cross_table_step` take: each ring, its
        #: ``[head, started]`` and its weights (actuator, then table)
        self.kernel = (np.zeros(max(size, 2)), np.zeros(2), np.asarray(self._wa, float),
                       np.zeros(max(size, 2)), np.zeros(2), np.asarray(self._wt, float))

    @staticmethod
    def _delay_weights(steps: float) -> list[float]:
        i = int(math.floor(steps))
        f = steps - i
        w = [0.0] * (i + 2)
        w[i] += 1.0 - f
        w[i + 1] += f
        return w

    def step(self, t: float, target: float, measured: float) -> float:
        """Actuator command: the target led by ``τ_A`` (lead) or delayed (align)."""
        return cross_step(self.kernel, target)

    def table_step(self, value: float) -> float:
        """Table reference (state-dependent part): led by ``τ_T`` or delayed."""
        return cross_table_step(self.kernel, value)
