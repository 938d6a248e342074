"""Adaptive time series (ATS) compensator (Chae, Kazemibidokhti & Ricles 2013).

The command is a combination of the target and its first two derivatives,

    x_c = a0 x_t + a1 ẋ_t + a2 ẍ_t,

whose coefficients are the least-squares fit, on a moving window, of the inverse
relation of the loading system: past commands against the measured response
and its derivatives, ``x_c ≈ a0 x_m + a1 ẋ_m + a2 ẍ_m``. With ``a0 ≈ 1`` the
coefficient ``a1`` is the delay (s) and ``a2`` mostly its square over two.

Published settings (METHODS.md) are the defaults: 1 s window, an update every 16
samples, start threshold 0.01 in, a0 = 1, a1 = 0.020 s, a2 = a1²/2 initially,
bounds a0 ∈ [0.9, 1.1], a1 ∈ [0, 0.06] s, a2 ∈ [0, 0.0032] s², rate limits
[2, 0.05, 0.001]/10 per update, a 6th-order 20 Hz Butterworth on displacement and
a 4th-order 10 Hz one on force.

:class:`SosFilter` (a Butterworth low-pass stepped by hand) lives here and is
reused by the other compensators.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError
from vlab.jit import njit

__all__ = ["AdaptiveTimeSeries", "SosFilter"]

_INCH = 0.0254


class SosFilter:
    """A Butterworth low-pass as discrete state space, stepped by hand with floats.

    The filter is a cascade of second-order sections, each a two-state discrete
    state-space block in transposed direct form (``y = b0 u + z1;
    z1' = b1 u − a1 y + z2; z2' = b2 u − a2 y``). Designed once with
    :func:`scipy.signal.butter` (bilinear transform with prewarping). The
    arithmetic is the kernels :func:`sos_step` and :func:`sos_reset`;
    :attr:`kernel` is what they take.

    Parameters
    ----------
    order : int
        Filter order, ≥ 1.
    cutoff_hz : float
        −3 dB frequency, Hz; must be below the Nyquist frequency ``0.5/dt``.
    dt : float
        Sample interval, s.
    """

    def __init__(self, order: int, cutoff_hz: float, dt: float) -> None:
        fs = 1.0 / dt
        if not (isinstance(order, (int, np.integer)) and order >= 1):
            raise InputError(f"filter order {order!r} must be an integer >= 1")
        if not (0 < cutoff_hz < 0.5 * fs):
            raise InputError(f"filter cutoff {cutoff_hz!r} Hz must be in (0, {0.5 * fs:g}) Hz "
                             "(below the Nyquist frequency of the loop)")
        sos = signal.butter(int(order), cutoff_hz, btype="low", fs=fs, output="sos")
        # per section: b0, b1, b2, a1, a2 (a0 = 1)
        self._coef = np.array([[float(c) for c in (s[0], s[1], s[2], s[4], s[5])] for s in sos])
        self._z = np.zeros((len(sos), 2))
        #: what :func:`sos_step` and :func:`sos_reset` take: (coefficients, states)
        self.kernel = (self._coef, self._z)

    def reset(self, value: float = 0.0) -> None:
        """Set the states to the steady state of a constant input ``value``.

        Parameters
        ----------
        value : float, optional
            The input that has been applied forever.
        """
        sos_reset(self.kernel, float(value))

    def step(self, u: float) -> float:
        """Filter one sample.

        Parameters
        ----------
        u : float
            Input sample.

        Returns
        -------
        float
            Output sample.
        """
        return sos_step(self.kernel, float(u))


@njit
def sos_reset(sos, value: float) -> None:
    """:meth:`SosFilter.reset` (a kernel): the states of a constant input applied forever.

    Parameters
    ----------
    sos : tuple
        :attr:`SosFilter.kernel`; its states are set.
    value : float
        The input.
    """
    coef, z = sos
    u = value
    for k in range(coef.shape[0]):
        b0, b1, b2, a1, a2 = coef[k, 0], coef[k, 1], coef[k, 2], coef[k, 3], coef[k, 4]
        gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
        y = gain * u
        z[k, 1] = b2 * u - a2 * y
        z[k, 0] = y - b0 * u
        u = y


@njit
def sos_step(sos, u: float) -> float:
    """:meth:`SosFilter.step` (a kernel): one sample through every section.

    Parameters
    ----------
    sos : tuple
        :attr:`SosFilter.kernel`; its states advance.
    u : float
        Input sample.

    Returns
    -------
    float
        Output sample.
    """
    coef, z = sos
    for k in range(coef.shape[0]):
        b0, b1, b2, a1, a2 = coef[k, 0], coef[k, 1], coef[k, 2], coef[k, 3], coef[k, 4]
        y = b0 * u + z[k, 0]
        z[k, 0] = b1 * u - a1 * y + z[k, 1]
        z[k, 1] = b2 * u - a2 * y
        u = y
    return u


@njit
def _solve3(g, s0: float, s1: float, s2: float):
    """Solve the 3×3 normal equations in ``g`` (4×4 Gram, last column the right side).

    Jacobi scaling ``s0, s1, s2`` then Cramer's rule, in floats; returns
    ``(solved, x0, x1, x2)``, ``solved`` False when singular.
    """
    m00 = g[0, 0] * s0 * s0; m01 = g[0, 1] * s0 * s1; m02 = g[0, 2] * s0 * s2
    m11 = g[1, 1] * s1 * s1; m12 = g[1, 2] * s1 * s2; m22 = g[2, 2] * s2 * s2
    r0 = g[0, 3] * s0; r1 = g[1, 3] * s1; r2 = g[2, 3] * s2
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * c01 + m02 * c02
    if not det > 1e-12:     # scaled matrix has a unit diagonal: det ≤ 1
        return False, 0.0, 0.0, 0.0
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    x0 = (c00 * r0 + c01 * r1 + c02 * r2) / det
    x1 = (c01 * r0 + c11 * r1 + c12 * r2) / det
    x2 = (c02 * r0 + c12 * r1 + c22 * r2) / det
    return True, x0 * s0, x1 * s1, x2 * s2


# ATS state in arrays (AdaptiveTimeSeries.kernel): floats, ints, parameters
_A0, _A1, _A2, _XT1, _XT2, _XT3, _XF1, _XF2, _CF1, _LAST_CMD = range(10)
_IDX, _COUNT, _SINCE, _ACTIVE, _STARTED, _UPDATES = range(6)
_INV_DT, _INV_DT2, _THRESHOLD, _BOUNDS, _RATES = 0, 1, 2, 3, 9


@njit
def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


#: window samples per block of the Gram matrix's partial sums (:func:`ats_update`)
GRAM_BLOCK = 16


@njit
def _gram(buf, part, dirty, g) -> None:
    """The 4×4 Gram matrix ``buf bufᵀ`` of the window, summed block by block.

    The window's samples fall in blocks of :data:`GRAM_BLOCK`; each block keeps
    the ten sums of products of its own samples (``part``), recomputed when a
    sample of it was replaced (``dirty``), and the Gram matrix is the sum of the
    blocks' in block order — the same sums as one product over the whole
    window, added in another order, without reading the whole window again at
    every update.
    """
    n = buf.shape[1]
    for b in range(part.shape[0]):
        if dirty[b] == 0:
            continue
        dirty[b] = 0
        s00 = s01 = s02 = s03 = s11 = s12 = s13 = s22 = s23 = s33 = 0.0
        for k in range(b * GRAM_BLOCK, min(n, (b + 1) * GRAM_BLOCK)):
            x0, x1, x2, x3 = buf[0, k], buf[1, k], buf[2, k], buf[3, k]
            s00 += x0 * x0
            s01 += x0 * x1
            s02 += x0 * x2
            s03 += x0 * x3
            s11 += x1 * x1
            s12 += x1 * x2
            s13 += x1 * x3
            s22 += x2 * x2
            s23 += x2 * x3
            s33 += x3 * x3
        p = part[b]
        p[0], p[1], p[2], p[3], p[4] = s00, s01, s02, s03, s11
        p[5], p[6], p[7], p[8], p[9] = s12, s13, s22, s23, s33
    s00 = s01 = s02 = s03 = s11 = s12 = s13 = s22 = s23 = s33 = 0.0
    for b in range(part.shape[0]):
        p = part[b]
        s00 += p[0]
        s01 += p[1]
        s02 += p[2]
        s03 += p[3]
        s11 += p[4]
        s12 += p[5]
        s13 += p[6]
        s22 += p[7]
        s23 += p[8]
        s33 += p[9]
    g[0, 0], g[1, 1], g[2, 2], g[3, 3] = s00, s11, s22, s33
    g[0, 1] = g[1, 0] = s01
    g[0, 2] = g[2, 0] = s02
    g[0, 3] = g[3, 0] = s03
    g[1, 2] = g[2, 1] = s12
    g[1, 3] = g[3, 1] = s13
    g[2, 3] = g[3, 2] = s23


@njit
def ats_update(ats) -> None:
    """One least-squares update of ATS's coefficients on the window (a kernel).

    The Gram matrix of the ring buffer (:func:`_gram`), the 3×3 solve, then
    the rate limits and bounds; skipped when the window does not excite the
    three regressors independently.

    Parameters
    ----------
    ats : tuple
        :attr:`AdaptiveTimeSeries.kernel`; its coefficients are updated.
    """
    _fm, _fc, buf, part, dirty, g, par, f, ints, _every = ats
    _gram(buf, part, dirty, g)
    d0, d1, d2 = g[0, 0], g[1, 1], g[2, 2]
    if not (d0 > 0 and d1 > 0 and d2 > 0):
        return
    ok, x0, x1, x2 = _solve3(g, 1.0 / math.sqrt(d0), 1.0 / math.sqrt(d1), 1.0 / math.sqrt(d2))
    if not ok:
        return
    b, r = _BOUNDS, _RATES
    f[_A0] = _clip(f[_A0] + _clip(x0 - f[_A0], -par[r], par[r]), par[b], par[b + 1])
    f[_A1] = _clip(f[_A1] + _clip(x1 - f[_A1], -par[r + 1], par[r + 1]), par[b + 2], par[b + 3])
    f[_A2] = _clip(f[_A2] + _clip(x2 - f[_A2], -par[r + 2], par[r + 2]), par[b + 4], par[b + 5])
    ints[_UPDATES] += 1


@njit
def ats_step(ats, target: float, measured: float) -> float:
    """:meth:`AdaptiveTimeSeries.step` (a kernel): store, adapt every few samples, command.

    Parameters
    ----------
    ats : tuple
        :attr:`AdaptiveTimeSeries.kernel`; its state advances.
    target : float
        Target due at the end of this step.
    measured : float
        Measurement at the end of the previous step.

    Returns
    -------
    float
        ``a0 x_t + a1 ẋ_t + a2 ẍ_t``.
    """
    fm, fc, buf, _part, dirty, _g, par, f, ints, every = ats
    if ints[_STARTED] == 0:
        f[_XT1] = target
        f[_XT2] = target
        f[_XT3] = target
        sos_reset(fm, measured)
        sos_reset(fc, measured)
        f[_XF1] = measured
        f[_XF2] = measured
        f[_CF1] = measured
        f[_LAST_CMD] = measured
        ints[_STARTED] = 1
    else:
        # the previous command and the measurement it produced
        xf = sos_step(fm, measured)
        cf = sos_step(fc, f[_LAST_CMD])
        # central differences at the previous filtered sample
        v = (xf - f[_XF2]) * 0.5 * par[_INV_DT]
        a = (xf - 2.0 * f[_XF1] + f[_XF2]) * par[_INV_DT2]
        if ints[_COUNT] >= 2:
            i = ints[_IDX]
            buf[0, i] = f[_XF1]
            buf[1, i] = v
            buf[2, i] = a
            buf[3, i] = f[_CF1]
            dirty[i // GRAM_BLOCK] = 1
            ints[_IDX] = i + 1 if i + 1 < buf.shape[1] else 0
        ints[_COUNT] += 1
        f[_XF2] = f[_XF1]
        f[_XF1] = xf
        f[_CF1] = cf
        if ints[_ACTIVE] == 0 and abs(measured) > par[_THRESHOLD]:
            ints[_ACTIVE] = 1
        if ints[_ACTIVE] != 0:
            ints[_SINCE] += 1
            if ints[_SINCE] >= every:
                ints[_SINCE] = 0
                ats_update(ats)
    xt1, xt2, xt3 = f[_XT1], f[_XT2], f[_XT3]
    # second-order accurate backward differences at the newest target
    vt = (3.0 * target - 4.0 * xt1 + xt2) * 0.5 * par[_INV_DT]
    at = (2.0 * target - 5.0 * xt1 + 4.0 * xt2 - xt3) * par[_INV_DT2]
    out = f[_A0] * target + f[_A1] * vt + f[_A2] * at
    f[_XT3] = xt2
    f[_XT2] = xt1
    f[_XT1] = target
    f[_LAST_CMD] = out
    return out


class AdaptiveTimeSeries(Compensator):
    """Adaptive time series compensator, ATS (Chae, Kazemibidokhti & Ricles 2013).

    ``x_c(k) = a0 x_t(k) + a1 ẋ_t(k) + a2 ẍ_t(k)``, with the target derivatives
    from second-order backward differences of the target. Every
    ``update_every`` samples, once the measurement has exceeded ``threshold``,
    ``[a0, a1, a2]`` is re-identified by least squares on the last
    ``window_s`` of data, ``x_c ≈ a0 x_m + a1 ẋ_m + a2 ẍ_m``, then moved
    towards the estimate by at most ``rate_limits`` and clipped to ``bounds``.

    The measured displacement is low-pass filtered (Butterworth, ``filter_order``
    at ``filter_hz``) and differentiated by central differences; the command is
    passed through the same filter before entering the fit, so that the filter
    lag cancels out of the relation (a choice: filtering only the measurement
    would add the filter's ≈ 30 ms group delay at 20 Hz, 6th order, to ``a1``).
    The window lives in a preallocated ring buffer; its 4×4 Gram matrix is
    summed from partial sums over blocks of samples (only the blocks with new
    samples are recomputed) and the 3×3 system solved in floats.
    An update is skipped when the window does not excite the three regressors
    independently (a single sine makes ``x`` and ``ẍ`` collinear).

    Parameters
    ----------
    a0 : float, optional
        Initial ``a0`` (dimensionless).
    a1 : float, optional
        Initial ``a1``, s.
    a2 : float or None, optional
        Initial ``a2``, s². None: ``a1**2/2``.
    window_s : float, optional
        Length of the moving least-squares window, s.
    update_every : int, optional
        Samples between two least-squares updates.
    threshold : float or None, optional
        Adaptation starts once ``|x_m|`` has exceeded this, channel units. None:
        0.01 in = 2.54e-4 m for a displacement channel, 10 N for a force channel
        (a choice).
    bounds : sequence of three (low, high) pairs, optional
        Bounds on ``a0`` (1), ``a1`` (s), ``a2`` (s²).
    rate_limits : sequence of three floats, optional
        Largest change per update of ``a0``, ``a1`` (s), ``a2`` (s²).
    channel : {"displacement", "force"}, optional
        Chooses the default filter (6th order 20 Hz, or 4th order 10 Hz) and
        threshold.
    filter_order : int or None, optional
        Butterworth order; None: the channel's default.
    filter_hz : float or None, optional
        Butterworth cutoff, Hz; None: the channel's default.
    """

    name = "ats"
    summary = "Chae et al. (2013) adaptive time series: x_c = a0 x_t + a1 v_t + a2 a_t, least squares online"

    def __init__(self, a0: float = 1.0, a1: float = 0.020, a2: float | None = None,
                 window_s: float = 1.0, update_every: int = 16,
                 threshold: float | None = None,
                 bounds=((0.9, 1.1), (0.0, 0.06), (0.0, 0.0032)),
                 rate_limits=(0.2, 0.005, 0.0001),
                 channel: str = "displacement",
                 filter_order: int | None = None, filter_hz: float | None = None) -> None:
        if channel not in ("displacement", "force"):
            raise InputError(f"ats compensator: channel {channel!r} must be 'displacement' or "
                             "'force'")
        if a2 is None:
            a2 = 0.5 * a1 * a1
        try:
            bounds = tuple((float(lo), float(hi)) for lo, hi in bounds)
            rate_limits = tuple(float(r) for r in rate_limits)
        except (TypeError, ValueError):
            raise InputError("ats compensator: bounds must be three (low, high) pairs and "
                             "rate_limits three numbers") from None
        if len(bounds) != 3 or any(not lo <= hi for lo, hi in bounds):
            raise InputError(f"ats compensator: bounds {bounds!r} must be three (low, high) "
                             "pairs with low <= high, for a0 (1), a1 (s), a2 (s^2)")
        if len(rate_limits) != 3 or any(not (r > 0 and math.isfinite(r)) for r in rate_limits):
            raise InputError(f"ats compensator: rate_limits {rate_limits!r} must be three "
                             "positive numbers (a0, a1 in s, a2 in s^2 per update)")
        if not (math.isfinite(window_s) and window_s > 0):
            raise InputError(f"ats compensator: window_s {window_s!r} s must be > 0")
        if isinstance(update_every, bool) or not isinstance(update_every, (int, np.integer)) \
                or update_every < 1:
            raise InputError(f"ats compensator: update_every {update_every!r} must be an "
                             "integer >= 1 (samples)")
        self.initial = (float(a0), float(a1), float(a2))
        self.window_s = float(window_s)
        self.update_every = int(update_every)
        self.channel = channel
        self.threshold = (threshold if threshold is not None
                          else (0.01 * _INCH if channel == "displacement" else 10.0))
        self.bounds = bounds
        self.rate_limits = rate_limits
        self.filter_order = filter_order if filter_order is not None else (6 if channel == "displacement" else 4)
        self.filter_hz = filter_hz if filter_hz is not None else (20.0 if channel == "displacement" else 10.0)
        self._f = np.zeros(10)
        self._ints = np.zeros(6, dtype=np.int64)
        self._f[_A0:_A2 + 1] = self.initial
        #: what :func:`ats_step` takes (built by :meth:`reset`)
        self.kernel = None

    @property
    def a0(self) -> float:
        """Coefficient of the target (1)."""
        return float(self._f[_A0])

    @property
    def a1(self) -> float:
        """Coefficient of the target velocity, s."""
        return float(self._f[_A1])

    @property
    def a2(self) -> float:
        """Coefficient of the target acceleration, s²."""
        return float(self._f[_A2])

    @property
    def updates(self) -> int:
        """Least-squares updates applied so far."""
        return int(self._ints[_UPDATES])

    def reset(self, plant: PlantModel) -> None:
        """Build the filters and the ring buffer for ``plant.dt``; restore the initial coefficients.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt`` only.
        """
        super().reset(plant)
        dt = plant.dt
        self._fm = SosFilter(self.filter_order, self.filter_hz, dt)
        self._fc = SosFilter(self.filter_order, self.filter_hz, dt)
        n = max(8, int(round(self.window_s / dt)))
        self._n = n
        # rows: filtered x_m, ẋ_m, ẍ_m, x_c (all at sample k−2), columns: time (ring)
        self._buf = np.zeros((4, n))
        # the window's Gram matrix by blocks of samples: partial sums, blocks changed since
        blocks = -(-n // GRAM_BLOCK)
        self._part = np.zeros((blocks, 10))
        self._dirty = np.ones(blocks, dtype=np.int64)
        self._gram = np.zeros((4, 4))
        self._f[:] = 0.0
        self._f[_A0:_A2 + 1] = self.initial
        self._ints[:] = 0
        par = np.zeros(12)
        par[_INV_DT] = 1.0 / dt
        par[_INV_DT2] = 1.0 / (dt * dt)
        par[_THRESHOLD] = self.threshold
        par[_BOUNDS:_BOUNDS + 6] = [v for pair in self.bounds for v in pair]
        par[_RATES:_RATES + 3] = self.rate_limits
        self._par = par
        self.kernel = (self._fm.kernel, self._fc.kernel, self._buf, self._part, self._dirty,
                       self._gram, par, self._f, self._ints, self.update_every)

    def step(self, t: float, target: float, measured: float) -> float:
        """Store the latest (command, measurement) pair, adapt every ``update_every`` samples, command.

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : float
            Target due at the end of this step.
        measured : float
            Measurement at the end of the previous step (the response to the
            previous command).

        Returns
        -------
        float
            ``a0 x_t + a1 ẋ_t + a2 ẍ_t``.
        """
        return ats_step(self.kernel, float(target), float(measured))
