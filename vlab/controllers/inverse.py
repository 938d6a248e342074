"""Inverse compensation (Chen & Ricles 2009) and its adaptive form (Chen & Ricles 2010).

Chen & Ricles model the delayed actuator as a first-order discrete lag that covers
``1/α`` of the remaining distance each step,

    x_m(k) = x_c(k)/α + (1 − 1/α) x_m(k−1),      i.e.  G_a(z) = z / (α z − (α − 1)),

and compensate it with its inverse,

    x_c(k) = α x_t(k) − (α − 1) x_t(k−1),        α ≈ τ/Δt.

The adaptive version corrects ``α`` online from a tracking indicator built from
the area enclosed by the target-measured (synchronised subspace) hysteresis.
"""

from __future__ import annotations

import math

from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError

__all__ = ["InverseCompensation", "AdaptiveInverseCompensation"]


def _check_alpha(owner: str, alpha) -> None:
    if alpha is not None and not (math.isfinite(alpha) and alpha >= 1.0):
        raise InputError(f"{owner}: alpha {alpha!r} (delay in steps) must be a finite number "
                         ">= 1 (or None to use plant.delay_s/dt)")


class InverseCompensation(Compensator):
    """Inverse compensation of a first-order discrete actuator lag (Chen & Ricles 2009).

    ``x_c(k) = α x_t(k) − (α − 1) x_t(k−1)``: the exact inverse of the lag
    ``x_m(k) = x_c(k)/α + (1 − 1/α) x_m(k−1)`` that Chen & Ricles take for a
    delayed actuator, so on that plant the measurement equals the target.

    Parameters
    ----------
    alpha : float or None, optional
        Delay constant ``α ≥ 1`` (dimensionless, steps). None: ``α = τ/Δt`` with
        ``τ = plant.delay_s`` at :meth:`reset` (clipped to ≥ 1).

    Notes
    -----
    The compensator is linear extrapolation by ``α − 1`` steps. Chen & Ricles
    count the delay from the moment the command is issued (the start of the
    step), so ``α = τ/Δt`` cancels a lag of ``(α − 1) Δt`` of the end-of-step
    measurement; if ``plant.delay_s`` is the lag of the end-of-step measurement
    behind the command, about one step ``Δt`` of it remains uncompensated
    (0.24 ms at 4096 Hz, 1 ms at 1 kHz). Pass ``alpha`` explicitly to choose.
    """

    name = "inverse"
    summary = "Chen & Ricles (2009) inverse compensation of a first-order discrete lag, alpha = tau/dt"

    def __init__(self, alpha: float | None = None) -> None:
        _check_alpha("inverse compensator", alpha)
        self.alpha_param = alpha
        self.alpha = 1.0 if alpha is None else float(alpha)
        self._prev = 0.0
        self._started = False

    def reset(self, plant: PlantModel) -> None:
        """Set ``α`` (from ``plant.delay_s/plant.dt`` when not given).

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt`` and ``plant.delay_s``.
        """
        super().reset(plant)
        if self.alpha_param is None:
            self.alpha = max(1.0, float(plant.delay_s) / plant.dt)
        else:
            self.alpha = float(self.alpha_param)
        self._prev = 0.0
        self._started = False

    def step(self, t: float, target: float, measured: float) -> float:
        """Return ``α x_t(k) − (α − 1) x_t(k−1)``.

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
            self._prev = target
            self._started = True
        a = self.alpha
        out = a * target - (a - 1.0) * self._prev
        self._prev = target
        return out


class AdaptiveInverseCompensation(Compensator):
    """Inverse compensation with ``α`` adapted from a tracking indicator (Chen & Ricles 2010).

    The command is ``x_c(k) = α_k x_t(k) − (α_k − 1) x_t(k−1)`` and ``α`` follows

        α_k = α_es + Δα_k,   Δα_k = [k_p TI_k + k_i Σ_{j≤k} TI_j Δt] / Δt,

    a proportional-integral law on the tracking indicator ``TI``, with ``α_es``
    the initial estimate. ``TI`` is half the difference of the two running areas
    of the synchronised subspace plot (measured against target),

        A_TI(k) = A_TI(k−1) + ½ (x_t(k) + x_t(k−1)) (x_m(k) − x_m(k−1)),
        B_TI(k) = B_TI(k−1) + ½ (x_m(k) + x_m(k−1)) (x_t(k) − x_t(k−1)),
        TI(k) = ½ (A_TI(k) − B_TI(k)),

    which grows when the measurement lags the target and falls when it leads
    (for ``x_m(t) = x_t(t − δ)`` it grows at ``δ·⟨ẋ_t²⟩``), and is blind to
    amplitude errors.

    What is implemented beyond the paper's structure (choices):

    * each area increment is divided by an exponentially weighted mean square of
      the target velocity (time constant ``velocity_window_s``, corrected for its
      start-up bias, floored at ``v_min**2``), so ``TI`` integrates the residual delay itself (s²) and the
      gains do not depend on the displacement amplitude: the compensated delay
      ``α Δt`` then obeys ``d²/dt² + k_p d/dt + k_i = forcing`` (``k_p`` in 1/s,
      ``k_i`` in 1/s²);
    * ``α`` is clipped to ``[1, max_delay_s/Δt]`` and the integral is frozen while
      it is clipped (anti-windup); nothing adapts while the target velocity RMS
      is below ``v_min``.

    Parameters
    ----------
    alpha0 : float or None, optional
        Initial estimate ``α_es ≥ 1`` (steps). None: ``plant.delay_s/Δt``.
    k_p : float, optional
        Proportional gain on the normalised tracking indicator, 1/s.
    k_i : float, optional
        Integral gain on the normalised tracking indicator, 1/s².
    max_delay_s : float, optional
        Largest delay the compensator may assume, s (upper bound of ``α Δt``).
    v_min : float, optional
        Target velocity RMS below which nothing adapts, m/s (or N/s).
    velocity_window_s : float, optional
        Time constant of the running mean square of the target velocity, s.
    """

    name = "adaptive-inverse"
    summary = "Chen & Ricles (2010) adaptive inverse compensation, alpha tuned by a tracking indicator"

    def __init__(self, alpha0: float | None = None, k_p: float = 3.0, k_i: float = 2.0,
                 max_delay_s: float = 0.1, v_min: float = 1e-4,
                 velocity_window_s: float = 0.5) -> None:
        _check_alpha("adaptive-inverse compensator", alpha0)
        for label, value in (("k_p", k_p), ("k_i", k_i)):
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"adaptive-inverse compensator: {label} {value!r} must be a "
                                 "finite number >= 0")
        for label, value in (("max_delay_s", max_delay_s), ("v_min", v_min),
                             ("velocity_window_s", velocity_window_s)):
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"adaptive-inverse compensator: {label} {value!r} must be a "
                                 "finite number > 0")
        self.alpha0 = alpha0
        self.k_p = float(k_p)
        self.k_i = float(k_i)
        self.max_delay_s = float(max_delay_s)
        self.v_min = float(v_min)
        self.velocity_window_s = float(velocity_window_s)
        self.alpha = 1.0
        self.alpha_es = 1.0
        self.tracking_indicator = 0.0
        self._zero_state()

    def _zero_state(self) -> None:
        self.tracking_indicator = 0.0   # normalised TI, s²
        self.area_a = 0.0               # A_TI, raw (channel units²)
        self.area_b = 0.0               # B_TI, raw
        self._ti_int = 0.0              # Σ TI Δt, s³
        self._ms_v = 0.0                # running mean square of target velocity
        self._ms_w = 0.0                # its total weight (1 − λⁿ)
        self._xt1 = self._xt2 = 0.0     # x_t(k−1), x_t(k−2)
        self._xm1 = 0.0                 # x_m(k−2) (the measurement before the latest)
        self._n = 0

    def reset(self, plant: PlantModel) -> None:
        """Set the initial ``α`` and clear the indicator.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt`` and, when ``alpha0`` is None, ``plant.delay_s``.
        """
        super().reset(plant)
        dt = plant.dt
        a0 = float(plant.delay_s) / dt if self.alpha0 is None else float(self.alpha0)
        self.alpha_max = max(1.0, self.max_delay_s / dt)
        self.alpha_es = min(max(1.0, a0), self.alpha_max)
        self.alpha = self.alpha_es
        self._lam = math.exp(-dt / self.velocity_window_s)
        self._vmin2 = self.v_min ** 2
        self._zero_state()

    def step(self, t: float, target: float, measured: float) -> float:
        """Update the tracking indicator with the latest measurement, adapt ``α``, command.

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : float
            Target due at the end of this step.
        measured : float
            Measurement at the end of the previous step, paired with the
            previous target.

        Returns
        -------
        float
            The command ``α x_t(k) − (α − 1) x_t(k−1)``.
        """
        dt = self.dt
        n = self._n
        if n == 0:
            self._xt1 = self._xt2 = target
            self._xm1 = measured
        elif n >= 2:
            # pair (x_t(k−1), x_m(k−1)) with (x_t(k−2), x_m(k−2))
            xt_new, xt_old = self._xt1, self._xt2
            xm_new, xm_old = measured, self._xm1
            da = 0.5 * (xt_new + xt_old) * (xm_new - xm_old)
            db = 0.5 * (xm_new + xm_old) * (xt_new - xt_old)
            self.area_a += da
            self.area_b += db
            v = (xt_new - xt_old) / dt
            lam = self._lam
            self._ms_v = lam * self._ms_v + (1.0 - lam) * v * v
            self._ms_w = lam * self._ms_w + (1.0 - lam)     # start-up bias correction
            ms = self._ms_v / self._ms_w
            if ms > self._vmin2:
                self.tracking_indicator += 0.5 * (da - db) / ms
                alpha = self.alpha_es + (self.k_p * self.tracking_indicator
                                         + self.k_i * self._ti_int) / dt
                if alpha < 1.0:
                    alpha = 1.0
                elif alpha > self.alpha_max:
                    alpha = self.alpha_max
                else:
                    self._ti_int += self.tracking_indicator * dt
                self.alpha = alpha
        self._xm1 = measured
        self._n = n + 1
        a = self.alpha
        out = a * target - (a - 1.0) * self._xt1
        self._xt2 = self._xt1
        self._xt1 = target
        return out
