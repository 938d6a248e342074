"""Feed-forward error compensation (Elkhoraibi & Mosalam 2007; seed 003).

The tracking error of the bare loading system, identified beforehand as a
function of the commanded velocity, is added to the command:

    x_c(k) = x_t(k) + ê(ẋ_t(k)),     ê(v) ≈ E[x_c − x_m | ẋ_c = v].

For a channel that lags by ``τ`` the error is about ``τ·v`` and the compensator
becomes a first-order predictor; a velocity-dependent lag (valve saturation,
friction) shows up as a curved ``ê``. Berkeley identified ``ê`` from runs on the
bare table (seed 003); here :meth:`FeedforwardError.reset` does the same with
``plant.simulate``.
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError
from vlab.jit import njit

__all__ = ["FeedforwardError", "identification_commands", "fit_error_table",
           "feedforward_error_estimate", "feedforward_error_step"]


def identification_commands(dt: float, v_max: float, levels=(0.25, 0.5, 1.0),
                            band_hz=(0.2, 5.0), duration_s: float = 4.0,
                            seed: int = 0) -> list[np.ndarray]:
    """Band-limited random commands whose peak velocity is ``level·v_max``.

    Each is a sum of 40 sines with random phases and frequencies spread evenly
    over ``band_hz``, amplitudes falling as 1/f (displacement-like), a 0.5 s
    cosine taper at both ends, scaled so that its peak velocity is
    ``level·v_max``.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    v_max : float
        Largest commanded velocity, channel units/s.
    levels : sequence of float, optional
        Peak velocities as fractions of ``v_max``, one command per level.
    band_hz : (float, float), optional
        Frequency band, Hz.
    duration_s : float, optional
        Length of each command, s.
    seed : int, optional
        Seed of the random phases.

    Returns
    -------
    list of ndarray
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    f = np.linspace(band_hz[0], band_hz[1], 40)
    taper = np.ones(n)
    nt = min(n // 2, int(round(0.5 / dt)))
    if nt > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(nt) / nt)
        taper[:nt] = ramp
        taper[n - nt:] = ramp[::-1]
    out = []
    for level in levels:
        phase = rng.uniform(0, 2 * np.pi, f.size)
        x = (np.sin(2 * np.pi * f[None, :] * t[:, None] + phase[None, :]) / f[None, :]).sum(axis=1)
        x *= taper
        v = np.gradient(x, dt)
        out.append(x * (level * v_max / np.max(np.abs(v))))
    return out


def fit_error_table(velocity: np.ndarray, error: np.ndarray, n_bins: int = 20,
                    min_count: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Odd, monotone lookup table of the error against the velocity.

    The samples are folded onto ``v ≥ 0`` with odd symmetry
    (``ê(−v) = −ê(v)``), averaged in ``n_bins`` equal bins up to the 99.5th
    percentile of ``|v|``, bins with fewer than ``min_count`` samples dropped,
    then made monotone in the direction of the overall trend by
    pool-adjacent-violators (weighted by the bin counts). ``(0, 0)`` heads the
    table.

    Parameters
    ----------
    velocity, error : ndarray
        Samples of the commanded velocity and of the tracking error.
    n_bins : int, optional
        Number of velocity bins.
    min_count : int, optional
        Fewest samples a bin needs.

    Returns
    -------
    (v, e) : tuple of ndarray
        Increasing velocities from 0 and the error at each.
    """
    v = np.asarray(velocity, float)
    e = np.asarray(error, float)
    sgn = np.where(v < 0, -1.0, 1.0)
    av, ae = np.abs(v), e * sgn
    top = float(np.percentile(av, 99.5))
    if not top > 0:
        raise InputError("feedforward-error compensator: the identification runs did not move "
                         "(zero velocity); check plant.simulate and v_max")
    edges = np.linspace(0.0, top, n_bins + 1)
    idx = np.clip(np.searchsorted(edges, av, side="right") - 1, 0, n_bins - 1)
    keep = av <= top
    cnt = np.bincount(idx[keep], minlength=n_bins).astype(float)
    sv = np.bincount(idx[keep], weights=av[keep], minlength=n_bins)
    se = np.bincount(idx[keep], weights=ae[keep], minlength=n_bins)
    ok = cnt >= min_count
    if ok.sum() < 2:
        raise InputError("feedforward-error compensator: too few identification samples per "
                         "velocity bin; lengthen duration_s or lower n_bins")
    vc, ec, wc = sv[ok] / cnt[ok], se[ok] / cnt[ok], cnt[ok]
    slope = float(np.sum(wc * vc * ec) / np.sum(wc * vc * vc))
    direction = 1.0 if slope >= 0 else -1.0
    # pool adjacent violators on direction·e (non-decreasing)
    vals = list(direction * ec)
    wts = list(wc)
    blocks = [[vals[0], wts[0], 1]]
    for val, wt in zip(vals[1:], wts[1:]):
        blocks.append([val, wt, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            v2, w2, n2 = blocks.pop()
            v1, w1, n1 = blocks.pop()
            blocks.append([(v1 * w1 + v2 * w2) / (w1 + w2), w1 + w2, n1 + n2])
    mono = np.concatenate([[b[0]] * b[2] for b in blocks]) * direction
    return np.concatenate([[0.0], vc]), np.concatenate([[0.0], mono])


class FeedforwardError(Compensator):
    """Add the identified tracking error, a function of the commanded velocity, to the target.

    At :meth:`reset`, ``plant.simulate`` runs the bare loading system on
    band-limited random commands at several velocity levels
    (:func:`identification_commands`); the error ``x_c − x_m`` against the
    commanded velocity becomes an odd, monotone lookup table
    (:func:`fit_error_table`), or an odd polynomial when ``degree`` is given.
    In :meth:`step` the target velocity (second-order backward difference) is
    looked up (linear interpolation; beyond the table, the secant slope of its
    last point) and the error added to the target.

    Parameters
    ----------
    v_max : float, optional
        Peak commanded velocity of the identification runs, channel units/s;
        cover the velocities of the planned test.
    levels : sequence of float, optional
        Peak velocities of the identification runs as fractions of ``v_max``.
    band_hz : (float, float), optional
        Frequency band of the identification commands, Hz.
    duration_s : float, optional
        Length of each identification run, s (the first and last 0.5 s are
        tapered and left out of the fit).
    n_bins : int, optional
        Velocity bins of the lookup table.
    degree : int or None, optional
        None: lookup table. An odd integer (1, 3, 5): least-squares odd
        polynomial ``ê(v) = Σ c_j v^j`` instead.
    seed : int, optional
        Seed of the identification commands.

    Notes
    -----
    Without ``plant.simulate`` the error is taken as that of a pure delay,
    ``ê(v) = plant.delay_s · v``.
    """

    name = "feedforward-error"
    summary = "Elkhoraibi & Mosalam (2007) feed-forward of the tracking error identified against velocity"

    def __init__(self, v_max: float = 0.1, levels=(0.25, 0.5, 1.0), band_hz=(0.2, 5.0),
                 duration_s: float = 4.0, n_bins: int = 20, degree: int | None = None,
                 seed: int = 0) -> None:
        if not (math.isfinite(v_max) and v_max > 0):
            raise InputError(f"feedforward-error compensator: v_max {v_max!r} (units/s) must "
                             "be > 0")
        try:
            levels = tuple(float(x) for x in levels)
            band_hz = (float(band_hz[0]), float(band_hz[1]))
        except (TypeError, ValueError, IndexError):
            raise InputError("feedforward-error compensator: levels must be numbers and band_hz "
                             "a (low, high) pair in Hz") from None
        if not levels or any(not (x > 0) for x in levels):
            raise InputError(f"feedforward-error compensator: levels {levels!r} must be "
                             "positive fractions of v_max")
        if not 0 < band_hz[0] < band_hz[1]:
            raise InputError(f"feedforward-error compensator: band_hz {band_hz!r} must be "
                             "(low, high) Hz with 0 < low < high")
        if not (math.isfinite(duration_s) and duration_s > 1.5):
            raise InputError(f"feedforward-error compensator: duration_s {duration_s!r} s must "
                             "be > 1.5")
        if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 2:
            raise InputError(f"feedforward-error compensator: n_bins {n_bins!r} must be an "
                             "integer >= 2")
        if degree is not None and degree not in (1, 3, 5, 7):
            raise InputError(f"feedforward-error compensator: degree {degree!r} must be an odd "
                             "integer 1..7 or None (lookup table)")
        self.v_max = float(v_max)
        self.levels = levels
        self.band_hz = band_hz
        self.duration_s = float(duration_s)
        self.n_bins = int(n_bins)
        self.degree = degree
        self.seed = int(seed)
        self.table_v = np.zeros(2)
        self.table_e = np.zeros(2)
        self.poly = None
        # [x_{k-1}, x_{k-2}, started] and [1/(2Δt), last table velocity, slope beyond it]
        self._state = np.zeros(3)
        self._coef = np.zeros(3)
        self._poly = np.zeros(0)
        self._kernel()

    def reset(self, plant: PlantModel) -> None:
        """Identify the error function on the bare loading system.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt`` and ``plant.simulate`` (``plant.delay_s`` when
            ``simulate`` is None).
        """
        super().reset(plant)
        dt = plant.dt
        if plant.simulate is None:
            vel = np.array([0.0, self.v_max])
            err = np.array([0.0, float(plant.delay_s) * self.v_max])
            self._set_table(vel, err)
            self.poly = None if self.degree is None else [0.0, float(plant.delay_s)]
        else:
            vs, es = [], []
            skip = int(round(0.5 / dt))
            for cmd in identification_commands(dt, self.v_max, self.levels, self.band_hz,
                                               self.duration_s, self.seed):
                meas = np.asarray(plant.simulate(cmd), float)
                if meas.shape != cmd.shape or not np.all(np.isfinite(meas)):
                    raise InputError("feedforward-error compensator: plant.simulate must return "
                                     f"a finite history of shape {cmd.shape}, found "
                                     f"{getattr(meas, 'shape', None)}")
                vel = np.empty_like(cmd)
                vel[2:] = (3.0 * cmd[2:] - 4.0 * cmd[1:-1] + cmd[:-2]) / (2.0 * dt)
                vel[:2] = vel[2]
                sl = slice(skip, cmd.size - skip)
                vs.append(vel[sl])
                es.append((cmd - meas)[sl])
            vel = np.concatenate(vs)
            err = np.concatenate(es)
            if self.degree is None:
                tv, te = fit_error_table(vel, err, self.n_bins)
                self._set_table(tv, te)
                self.poly = None
            else:
                powers = np.arange(1, self.degree + 1, 2)
                scale = float(np.max(np.abs(vel)))
                basis = (vel[:, None] / scale) ** powers[None, :]
                c, *_ = np.linalg.lstsq(basis, err, rcond=None)
                coeffs = [0.0] * (self.degree + 1)
                for p, cj in zip(powers, c):
                    coeffs[p] = float(cj / scale ** p)
                self.poly = coeffs
                self._set_table(np.array([0.0, 1.0]), np.array([0.0, coeffs[1]]))
        self._poly = np.zeros(0) if self.poly is None else np.array(self.poly, float)
        self._coef[0] = 0.5 / dt
        self._state[:] = 0.0
        self._kernel()

    def _set_table(self, v: np.ndarray, e: np.ndarray) -> None:
        self.table_v = np.ascontiguousarray(v, float)
        self.table_e = np.ascontiguousarray(e, float)
        vlast = float(self.table_v[-1])
        self._coef[1] = vlast
        self._coef[2] = float(self.table_e[-1]) / vlast if vlast > 0 else 0.0
        self._kernel()

    def _kernel(self) -> None:
        #: what :func:`feedforward_error_step` takes (rebuilt when the table changes)
        self.kernel = (self._state, self.table_v, self.table_e, self._coef, self._poly)

    def error_estimate(self, velocity: float) -> float:
        """The identified tracking error at a commanded velocity.

        Parameters
        ----------
        velocity : float
            Commanded velocity, channel units/s.

        Returns
        -------
        float
            The error ``ê``, channel units.
        """
        return feedforward_error_estimate(self.kernel, velocity)

    def step(self, t: float, target: float, measured: float) -> float:
        """Return the target plus the error expected at its velocity.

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
        return feedforward_error_step(self.kernel, target)


@njit
def feedforward_error_estimate(ff, velocity: float) -> float:
    """:meth:`FeedforwardError.error_estimate` (a kernel): the error at a commanded velocity.

    Parameters
    ----------
    ff : tuple
        :attr:`FeedforwardError.kernel`.
    velocity : float
        Commanded velocity, channel units/s.

    Returns
    -------
    float
        The error ``ê``, channel units.
    """
    _state, tv, te, c, poly = ff
    if poly.size > 0:
        out = 0.0
        for p in range(poly.size - 1, 0, -1):
            out = (out + poly[p]) * velocity
        return out
    av = velocity if velocity >= 0 else -velocity
    if av >= c[1]:
        e = c[2] * av
    else:
        lo, hi = 0, tv.size - 1
        while hi - lo > 1:
            mid = (lo + hi) >> 1
            if tv[mid] <= av:
                lo = mid
            else:
                hi = mid
        f = (av - tv[lo]) / (tv[hi] - tv[lo])
        e = te[lo] + f * (te[hi] - te[lo])
    return e if velocity >= 0 else -e


@njit
def feedforward_error_step(ff, target: float) -> float:
    """:meth:`FeedforwardError.step` (a kernel): the target plus the error at its velocity.

    Parameters
    ----------
    ff : tuple
        :attr:`FeedforwardError.kernel`; its target history is advanced.
    target : float
        Target due at the end of this step.

    Returns
    -------
    float
        The command.
    """
    state, c = ff[0], ff[3]
    if state[2] == 0.0:
        state[0] = target
        state[1] = target
        state[2] = 1.0
    v = (3.0 * target - 4.0 * state[0] + state[1]) * c[0]
    state[1] = state[0]
    state[0] = target
    return target + feedforward_error_estimate(ff, v)
