"""One ground-motion record: :class:`Motion`, a uniformly sampled acceleration history.

Units inside vlab are SI: acceleration in m/s², time in s. Sample ``k`` of a
record is the ground acceleration at ``t = k·dt``; the first sample is at
``t = 0``. Every processing step (scaling, time scaling, truncation,
resampling, padding, baseline correction) returns a new :class:`Motion`; a
Motion never changes after it is made.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from scipy import signal
from scipy.interpolate import make_interp_spline

from vlab.errors import InputError

#: Standard gravity, m/s² (the "g" in which records are usually given).
G = 9.80665

__all__ = ["G", "Motion"]


def _positive(value, what: str, unit: str) -> float:
    """``value`` as a finite float > 0, else :class:`InputError`."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} {value!r}: expected a number > 0 {unit}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise InputError(f"{what} {value!r} {unit}: expected a finite number > 0 {unit}")
    return x


@dataclass(frozen=True, eq=False)
class Motion:
    """A ground-acceleration history sampled at a constant step.

    Parameters
    ----------
    name : str
        A label for reports (file stem, record name or synthetic spec).
    dt : float
        Sample interval, s (> 0).
    acc : array_like
        Ground acceleration, m/s²; ``acc[k]`` is the value at ``t = k·dt``.
        Stored as a read-only 1-D float64 copy.

    Raises
    ------
    InputError
        When ``dt`` is not a finite positive number, or ``acc`` is empty, not
        one-dimensional or holds a non-finite value.

    Notes
    -----
    Between samples the acceleration is taken as linear (the convention of the
    exact piecewise-linear SDOF recursion in :mod:`vlab.motion.spectrum`).
    Two Motions are equal when name, dt and every sample are equal.
    """

    name: str
    dt: float
    acc: np.ndarray

    def __post_init__(self):
        dt = _positive(self.dt, f"motion {self.name!r}: time step", "s")
        try:
            acc = np.array(self.acc, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"motion {self.name!r}: acceleration is not an array of numbers") from None
        if acc.ndim != 1:
            raise InputError(
                f"motion {self.name!r}: acceleration must be one-dimensional, found shape {acc.shape}")
        if acc.size == 0:
            raise InputError(f"motion {self.name!r}: acceleration has no samples; expected at least 1")
        bad = np.flatnonzero(~np.isfinite(acc))
        if bad.size:
            raise InputError(
                f"motion {self.name!r}: sample {bad[0]} is {acc[bad[0]]!r}; expected finite values in m/s²")
        acc.setflags(write=False)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "acc", acc)
        object.__setattr__(self, "name", str(self.name))

    # -- construction ---------------------------------------------------------------
    @classmethod
    def from_g(cls, name: str, dt: float, acc_g) -> "Motion":
        """Make a Motion from an acceleration history given in g.

        Parameters
        ----------
        name : str
            Label of the record.
        dt : float
            Sample interval, s.
        acc_g : array_like
            Ground acceleration in g (9.80665 m/s²).

        Returns
        -------
        Motion
            The record, acceleration converted to m/s².
        """
        return cls(name, dt, np.asarray(acc_g, dtype=float) * G)

    # -- views ------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.acc.size)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Motion):
            return NotImplemented
        return (self.name == other.name and self.dt == other.dt
                and np.array_equal(self.acc, other.acc))

    __hash__ = None  # equal Motions are not interchangeable as keys: arrays are mutable types

    def __repr__(self) -> str:
        return (f"Motion(name={self.name!r}, dt={self.dt!r}, n={len(self)}, "
                f"duration={self.duration:.4g} s, pga={self.pga_g:.4g} g)")

    @property
    def time(self) -> np.ndarray:
        """Sample times ``k·dt``, s (a new array)."""
        return np.arange(len(self)) * self.dt

    @property
    def duration(self) -> float:
        """Time of the last sample, ``(n − 1)·dt``, s."""
        return (len(self) - 1) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration ``max |acc|``, m/s²."""
        return float(np.max(np.abs(self.acc)))

    @property
    def pga_g(self) -> float:
        """Peak ground acceleration in g."""
        return self.pga / G

    def velocity(self) -> np.ndarray:
        """Ground velocity from rest, m/s (trapezoidal integration, exact for linear acc)."""
        a = self.acc
        v = np.zeros_like(a)
        v[1:] = np.cumsum(0.5 * (a[1:] + a[:-1])) * self.dt
        return v

    def displacement(self) -> np.ndarray:
        """Ground displacement from rest, m (exact for acceleration linear between samples)."""
        a, dt = self.acc, self.dt
        v = self.velocity()
        d = np.zeros_like(a)
        d[1:] = np.cumsum(v[:-1] * dt + (2.0 * a[:-1] + a[1:]) * dt * dt / 6.0)
        return d

    def arias_intensity(self) -> float:
        """Arias intensity ``π/(2g) ∫ a² dt``, m/s."""
        a = self.acc
        return float(np.pi / (2.0 * G) * np.sum(0.5 * (a[1:] ** 2 + a[:-1] ** 2)) * self.dt)

    def significant_duration(self, start: float = 0.05, end: float = 0.95) -> float:
        """Time between two fractions of the Arias intensity (Trifunac–Brady), s.

        Parameters
        ----------
        start, end : float
            Fractions of the total Arias intensity bounding the interval
            (0 ≤ start < end ≤ 1); the defaults give the 5–95 % duration.

        Returns
        -------
        float
            The significant duration, s (0 for a record of zeros).
        """
        if not 0.0 <= start < end <= 1.0:
            raise InputError(f"significant duration bounds {start!r}, {end!r}: expected 0 ≤ start < end ≤ 1")
        a2 = self.acc ** 2
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (a2[1:] + a2[:-1]))))
        if cum[-1] <= 0.0:
            return 0.0
        cum /= cum[-1]
        t = self.time
        return float(np.interp(end, cum, t) - np.interp(start, cum, t))

    def bracketed_duration(self, fraction: float = 0.25) -> float:
        """Time from the first to the last sample with ``|a| ≥ fraction·PGA``, s.

        With the default 0.25 this is the "strong part" of a time history as
        the qualification standards (IEEE 344, IEEE 693) count it.

        Parameters
        ----------
        fraction : float
            Threshold as a fraction of the PGA, in (0, 1].

        Returns
        -------
        float
            The bracketed duration, s (0 for a record of zeros).
        """
        if not 0.0 < fraction <= 1.0:
            raise InputError(f"bracketed duration threshold {fraction!r}: expected 0 < fraction ≤ 1")
        if self.pga == 0.0:
            return 0.0
        idx = np.flatnonzero(np.abs(self.acc) >= fraction * self.pga)
        return float((idx[-1] - idx[0]) * self.dt)

    def summary(self) -> dict:
        """The record as report.json shows it.

        Returns
        -------
        dict
            ``{"name", "pga_g", "dt_s", "duration_s"}``.
        """
        return {"name": self.name, "pga_g": self.pga_g, "dt_s": self.dt,
                "duration_s": self.duration}

    # -- new Motions -------------------------------------------------------------------
    def _with(self, acc=None, dt=None, name=None) -> "Motion":
        return Motion(self.name if name is None else name,
                      self.dt if dt is None else dt,
                      self.acc if acc is None else acc)

    def scaled(self, factor: float) -> "Motion":
        """The record with every acceleration multiplied by ``factor``.

        Parameters
        ----------
        factor : float
            Amplitude factor (finite; negative flips the sign).

        Returns
        -------
        Motion
            The scaled record.
        """
        try:
            f = float(factor)
        except (TypeError, ValueError):
            raise InputError(f"scale factor {factor!r}: expected a number") from None
        if not np.isfinite(f):
            raise InputError(f"scale factor {factor!r}: expected a finite number")
        return self._with(acc=self.acc * f)

    def scaled_to_pga(self, pga_g: float) -> "Motion":
        """The record scaled so that its peak ground acceleration is ``pga_g``.

        Parameters
        ----------
        pga_g : float
            Wanted peak ground acceleration, g (> 0).

        Returns
        -------
        Motion
            The scaled record.

        Raises
        ------
        InputError
            When ``pga_g`` is not a positive number or the record is all zeros.
        """
        target = _positive(pga_g, "PGA", "g")
        if self.pga == 0.0:
            raise InputError(f"motion {self.name!r} is all zeros: it cannot be scaled to PGA {target} g")
        return self._with(acc=self.acc * (target * G / self.pga))

    def time_scaled(self, s: float) -> "Motion":
        """Similitude time scaling: every time multiplied by ``s``.

        Parameters
        ----------
        s : float
            Time scale factor (> 0); ``dt`` becomes ``dt·s``, the samples stay
            the same. A test at length scale λ with equal accelerations uses
            ``s = √λ``. Accelerations are not changed: combine with
            :meth:`scaled` when the similitude scales them too.

        Returns
        -------
        Motion
            The record on the scaled time axis.
        """
        factor = _positive(s, "time scale", "(dimensionless)")
        return self._with(dt=self.dt * factor)

    def truncated(self, duration_s: float) -> "Motion":
        """The first ``duration_s`` seconds of the record.

        Parameters
        ----------
        duration_s : float
            Length to keep, s (> 0). Samples with ``t ≤ duration_s`` are kept;
            a record shorter than that is returned whole.

        Returns
        -------
        Motion
            The truncated record.
        """
        d = _positive(duration_s, "duration", "s")
        n = int(np.floor(d / self.dt + 1e-9)) + 1
        return self._with(acc=self.acc[: min(n, len(self))])

    def padded(self, seconds: float) -> "Motion":
        """The record followed by ``seconds`` of zero acceleration (free vibration).

        Parameters
        ----------
        seconds : float
            Length of the zero tail, s (≥ 0), rounded to whole samples.

        Returns
        -------
        Motion
            The padded record.
        """
        try:
            s = float(seconds)
        except (TypeError, ValueError):
            raise InputError(f"padding {seconds!r}: expected a number ≥ 0 s") from None
        if not np.isfinite(s) or s < 0.0:
            raise InputError(f"padding {seconds!r} s: expected a finite number ≥ 0 s")
        n = int(round(s / self.dt))
        return self._with(acc=np.concatenate((self.acc, np.zeros(n))))

    def resampled(self, dt: float) -> "Motion":
        """The record sampled at a new step ``dt`` (e.g. the loop rate).

        Parameters
        ----------
        dt : float
            New sample interval, s (> 0).

        Returns
        -------
        Motion
            The record on the grid ``k·dt``, ``k·dt ≤`` the original duration.

        Notes
        -----
        When the ratio of the steps is a fraction p/q with p, q ≤ 1000 (0.01 s
        → 0.001 s, 0.005 s → 0.002 s, ...) the record goes through a polyphase
        FIR resampler (:func:`scipy.signal.resample_poly`, Kaiser window
        β = 8, 40 taps per output-rate ratio): band-limited interpolation when
        upsampling (a sine below 0.7 of the old Nyquist frequency is kept to
        ≈ 1e-4), and when downsampling a low-pass whose stop band starts just
        above the new Nyquist frequency (≈ 80 dB down from 1.05·f_N on, pass
        band flat to ≈ 0.75·f_N), so that nothing aliases. The filter rings
        for a fraction of a second at a record that starts or ends abruptly. Otherwise the record is low-passed with a
        zero-phase Butterworth filter (order 8, at 0.8 of the new Nyquist
        frequency) when downsampling and then interpolated by a cubic spline.
        """
        new_dt = _positive(dt, "resampling step", "s")
        if abs(new_dt - self.dt) <= 1e-12 * self.dt:
            return self._with(dt=new_dt)
        n_old = len(self)
        n_new = int(np.floor(self.duration / new_dt + 1e-9)) + 1
        if n_old < 2:
            return self._with(dt=new_dt)
        ratio = self.dt / new_dt                 # new rate / old rate
        frac = Fraction(ratio).limit_denominator(1000)
        up, down = frac.numerator, frac.denominator
        if up <= 1000 and abs(up / down - ratio) <= 1e-9 * ratio:
            if down > up:                        # downsampling: stop band from the new Nyquist
                half = 20 * down
                h = signal.firwin(2 * half + 1, 0.9 / down, window=("kaiser", 8.0))
                out = signal.resample_poly(self.acc, up, down, window=h)
            else:                                # upsampling: band-limited interpolation
                half = 20 * up
                h = signal.firwin(2 * half + 1, 1.0 / up, window=("kaiser", 8.0))
                out = signal.resample_poly(self.acc, up, down, window=h)
            out = out[:n_new]
            if out.size < n_new:                  # cannot happen by construction; be safe
                out = np.concatenate((out, np.zeros(n_new - out.size)))
        else:
            x = self.acc
            if new_dt > self.dt:
                wn = 0.8 * self.dt / new_dt       # 0.8 of the new Nyquist, relative to the old
                sos = signal.butter(8, wn, output="sos")
                x = signal.sosfiltfilt(sos, x)
            spline = make_interp_spline(self.time, x, k=3 if n_old >= 4 else 1)
            out = spline(np.arange(n_new) * new_dt)
        return self._with(acc=out, dt=new_dt)

    def baseline_corrected(self, degree: int = 6) -> "Motion":
        """The record with the drift of its displacement removed.

        Parameters
        ----------
        degree : int
            Highest power of t in the polynomial fitted to the displacement
            (≥ 2).

        Returns
        -------
        Motion
            The corrected record: it starts and ends at rest, with zero
            velocity and displacement at both ends (to rounding).

        Notes
        -----
        Two steps. First a polynomial ``Σ c_j t^j`` (j = 2 … degree, so that
        the initial displacement and velocity stay zero) is fitted by least
        squares to the displacement and its second derivative is subtracted
        from the acceleration. Then a linear baseline ``a0 + a1·t`` is
        subtracted, chosen so that the final velocity and displacement are
        exactly zero. Both corrections are smooth and low in frequency: the
        response spectrum changes only well below the record's lowest
        significant frequency.
        """
        if int(degree) < 2:
            raise InputError(f"baseline polynomial degree {degree!r}: expected an integer ≥ 2")
        n = len(self)
        if n < 3:
            return self._with()
        T = self.duration
        tau = self.time / T                     # normalised time keeps the fit well conditioned
        d = self.displacement()
        powers = np.arange(2, int(degree) + 1)
        basis = tau[:, None] ** powers[None, :]
        coef, *_ = np.linalg.lstsq(basis, d, rcond=None)
        acc_fit = (tau[:, None] ** (powers - 2)[None, :]) @ (coef * powers * (powers - 1)) / T ** 2
        m = self._with(acc=self.acc - acc_fit)
        # end conditions: subtract a0 + a1 t with v(T) = 0, d(T) = 0 (exact for linear acc)
        vT, dT = m.velocity()[-1], m.displacement()[-1]
        A = np.array([[T, T ** 2 / 2.0], [T ** 2 / 2.0, T ** 3 / 6.0]])
        a0, a1 = np.linalg.solve(A, [vT, dT])
        return m._with(acc=m.acc - (a0 + a1 * self.time))
