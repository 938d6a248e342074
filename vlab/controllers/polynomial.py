"""Polynomial extrapolation of the target (Horiuchi et al. 1999).

The actuator lags the command by about ``τ``; the compensator therefore commands
the value the target will have ``τ`` later, predicted by the polynomial through
the newest ``order + 1`` target samples (METHODS.md, "Actuator delay and tracking
compensation")::

    order 1:  x̂ = s1 (1 + x) − s2 x
    order 2:  x̂ = s1 (1 + x)(2 + x)/2 − s2 x (2 + x) + s3 x (1 + x)/2
    order 3:  x̂ = 4 s1 − 6 s2 + 4 s3 − s4        (at x = 1)

with ``s1`` the newest sample and ``x = τ/Δt``. All three are the Lagrange
polynomial through the nodes ``0, −1, …, −order`` (in steps) evaluated at ``x``;
this module uses that general form, so every order accepts any ``x ≥ 0``.

:func:`lagrange_weights` is also used by the other compensators for backward
differences of the target.
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError

__all__ = ["PolynomialExtrapolation", "lagrange_weights"]


def lagrange_weights(order: int, x: float, deriv: int = 0) -> np.ndarray:
    """Weights of the samples at nodes ``0, −1, …, −order`` for a polynomial value.

    The polynomial of degree ``order`` through the samples ``s1`` (node 0, the
    newest), ``s2`` (node −1), …, evaluated (or its ``deriv``-th derivative) at
    ``x`` (in steps, ``x > 0`` ahead of the newest sample), is
    ``sum(w[j] * s[j+1])``. A derivative comes out per step**deriv: divide by
    ``dt**deriv`` for SI units.

    Parameters
    ----------
    order : int
        Degree of the polynomial (number of samples minus one), ≥ 0.
    x : float
        Evaluation point, in steps from the newest sample.
    deriv : int, optional
        Order of the derivative, ``0 ≤ deriv ≤ order``.

    Returns
    -------
    ndarray
        ``order + 1`` weights, newest sample first. The rule is exact for every
        polynomial of degree ≤ ``order``.
    """
    if order < 0 or not 0 <= deriv <= order:
        raise InputError(f"lagrange_weights: order {order} and deriv {deriv} must satisfy "
                         "0 <= deriv <= order")
    nodes = -np.arange(order + 1, dtype=float)
    if deriv == 0:
        # product form: exact and well conditioned
        w = np.ones(order + 1)
        for j in range(order + 1):
            for m in range(order + 1):
                if m != j:
                    w[j] *= (x - nodes[m]) / (nodes[j] - nodes[m])
        return w
    # w = d^deriv/dx^deriv [1, x, x², …] · V⁻¹ with V[j, i] = node_j**i
    vander = nodes[:, None] ** np.arange(order + 1)[None, :]
    powers = np.zeros(order + 1)
    for i in range(deriv, order + 1):
        powers[i] = math.factorial(i) / math.factorial(i - deriv) * x ** (i - deriv)
    return np.linalg.solve(vander.T, powers)


class PolynomialExtrapolation(Compensator):
    """Polynomial extrapolation of the target by the delay (Horiuchi et al. 1999).

    The command is the Lagrange polynomial through the newest ``order + 1``
    targets, evaluated ``x = τ/Δt`` steps ahead of the newest one. Order 1 is
    linear extrapolation ``s1 (1 + x) − s2 x``; order 3 at ``x = 1`` is
    ``4 s1 − 6 s2 + 4 s3 − s4`` (METHODS.md). The prediction of degree ``n`` is
    exact for a target that is a polynomial of degree ``n`` in time.

    Parameters
    ----------
    order : int, optional
        Degree of the extrapolating polynomial, 1, 2 or 3. Higher orders cancel
        more of the delay's phase and amplitude error at high frequency but
        amplify target noise by about ``x**order / order!``: at 4096 Hz and a
        24 ms delay (``x ≈ 98``) order 3 multiplies the third difference by
        ≈ 1.6·10⁵, so use it only with a smooth target.
    delay_s : float or None, optional
        Delay to predict over, s (``τ``). None: ``plant.delay_s`` at
        :meth:`reset`.

    Notes
    -----
    ``x = τ/Δt`` takes ``τ`` as the lag of the measurement behind the command in
    the loop's convention (the target of a step is due at its end, the
    measurement of that step is read at its end). Before ``order`` targets have
    been seen the missing ones are taken equal to the first target (no start-up
    jump).
    """

    name = "polynomial"
    summary = "Horiuchi (1999) polynomial extrapolation of the target by the delay, order 1-3"

    def __init__(self, order: int = 2, delay_s: float | None = None) -> None:
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in (1, 2, 3):
            raise InputError(f"polynomial compensator: order {order!r} must be 1, 2 or 3")
        if delay_s is not None and not (math.isfinite(delay_s) and delay_s >= 0):
            raise InputError(f"polynomial compensator: delay_s {delay_s!r} s must be a finite "
                             "number >= 0 (or None to use the plant's delay)")
        self.order = int(order)
        self.delay_s = delay_s
        self.x = 0.0
        self._w = (1.0, 0.0, 0.0, 0.0)
        self._s1 = self._s2 = self._s3 = 0.0
        self._started = False

    def reset(self, plant: PlantModel) -> None:
        """Compute the extrapolation weights for ``x = τ/plant.dt``.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt`` and, when ``delay_s`` is None, ``plant.delay_s``.
        """
        super().reset(plant)
        tau = plant.delay_s if self.delay_s is None else self.delay_s
        if not (math.isfinite(tau) and tau >= 0):
            raise InputError(f"polynomial compensator: plant delay {tau!r} s must be >= 0")
        self.x = float(tau) / plant.dt
        w = [float(v) for v in lagrange_weights(self.order, self.x)] + [0.0] * (3 - self.order)
        self._w = tuple(w)
        self._s1 = self._s2 = self._s3 = 0.0
        self._started = False

    def step(self, t: float, target: float, measured: float) -> float:
        """Return the target extrapolated ``τ`` ahead (channel units).

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : float
            Target due at the end of this step.
        measured : float
            Latest measurement (unused).

        Returns
        -------
        float
            The command.
        """
        if not self._started:
            self._s1 = self._s2 = self._s3 = target
            self._started = True
        w0, w1, w2, w3 = self._w
        out = w0 * target + w1 * self._s1 + w2 * self._s2 + w3 * self._s3
        self._s3 = self._s2
        self._s2 = self._s1
        self._s1 = target
        return out
