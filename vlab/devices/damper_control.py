"""Command laws of MR dampers: passive, clipped-optimal and overdriven clipped-optimal.

Seed 002 compares four ways of commanding the dampers (LABS.md):

* **passive-off** (0 V) and **passive-on** (PON: the maximum operational
  command, 2.5 V, held);
* **clipped-optimal** (COC; Dyke et al. 1996): an LQG regulator designed for
  an ideal actuator gives the desired force ``f_c = −K x̂``; the damper
  command is the maximum when the damper's measured force ``f`` should grow
  toward ``f_c`` and zero otherwise, ``v = V_max·H((f_c − f)·f)``;
* **overdriven clipped-optimal** (ODCOC; Friedman & Dyke 2013): the same
  decision, but the current is driven past its operating level while it
  rises (*overdriving*, a command above V_max until the coil current reaches
  the operating current) and pushed negative while it falls (*backdriving*,
  a negative command until the coil current has decayed), which speeds up a
  large damper whose coil is slow.

The regulator (:func:`design_lqg_regulator`) is designed on the linear model of
the whole structure with the control forces as inputs, a ground acceleration
modelled as white noise band-limited to 20 Hz (a first-order shaping filter
in the Kalman filter), the absolute floor accelerations as the regulated and
the measured outputs, ``R = I`` on the forces in kN and ``Q = q·I`` on the
accelerations in m/s² (LABS.md: q = 1e5 in Case I; 7e4 COC and 5e4 ODCOC in
Case II). The control forces are known inputs of the estimator (measured by
the dampers' load cells). Everything is discrete at the loop step (``dlqr``,
``dlqe``) and stepped by hand.

Sign conventions: control force ``f_j`` is the force damper ``j`` exerts on
the structure's DOF given by the positive entry of column ``j`` of ``Γ``;
``M ẍ + C ẋ + K x = Γ f − M ι ü_g``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import control as ct
import numpy as np

from vlab.errors import InputError
from vlab.jit import matvec, njit

__all__ = ["DAMPER_LAWS", "LQGRegulator", "design_lqg_regulator", "PassiveLaw",
           "ClippedOptimalLaw", "OverdrivenClippedOptimalLaw", "make_damper_law",
           "ControlledStructure", "lqr_band_limited_check", "AccelerationPrefilter",
           "lqg_regulator_step", "prefilter_step", "damper_law_step", "clipped_commands"]

#: Names accepted by ``damper.control``.
DAMPER_LAWS = ("passive-on", "clipped-optimal", "overdriven-clipped-optimal", "passive-off")


@dataclass(frozen=True)
class ControlledStructure:
    """The linear design model of a structure with control forces.

    Attributes
    ----------
    M, C, K : ndarray, shape (n, n)
        Mass (kg), damping (N·s/m) and stiffness (N/m) of the whole structure,
        control devices removed.
    iota : ndarray, shape (n,)
        Ground influence vector.
    gamma : ndarray, shape (n, nf)
        Placement of the control forces (force on each DOF per unit force).
    floors : tuple of int
        DOFs whose absolute accelerations are measured and regulated.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    iota: np.ndarray
    gamma: np.ndarray
    floors: tuple

    def state_space(self):
        """Continuous ``ż = A z + B f + E ü_g``, ``y = C_y z + D_y f`` (absolute accelerations).

        Returns
        -------
        A, B, E, Cy, Dy : ndarray
            With ``z = [x, ẋ]`` (m, m/s), ``f`` in N, ``ü_g`` in m/s².
        """
        n = self.M.shape[0]
        minv = np.linalg.inv(self.M)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ self.K, -minv @ self.C]])
        b = np.vstack([np.zeros((n, self.gamma.shape[1])), minv @ self.gamma])
        e = np.concatenate([np.zeros(n), -np.asarray(self.iota, float)])[:, None]
        fl = list(self.floors)
        cy = a[n:][fl]
        dy = b[n:][fl]
        return a, b, e, cy, dy



@njit
def _lqg_step(ad, bd, cy, dy, estimator_gain, gain, x, xp, tmp, yhat, innov, f_prev, desired,
              started, acc_abs, force) -> bool:
    """One step of :class:`LQGRegulator` on its arrays; returns ``started`` (True)."""
    if started:
        matvec(ad, x, xp)
        matvec(bd, f_prev, tmp)
        for i in range(xp.shape[0]):
            xp[i] += tmp[i]
    else:
        xp[:] = 0.0
    matvec(cy, xp, yhat)
    matvec(dy, force, innov)
    for i in range(yhat.shape[0]):
        innov[i] = acc_abs[i] - (yhat[i] + innov[i])
    matvec(estimator_gain, innov, x)
    for i in range(x.shape[0]):
        x[i] += xp[i]
    matvec(gain, x, desired)
    for i in range(desired.shape[0]):
        desired[i] = -desired[i]
    f_prev[:] = force
    return True


@njit
def _biquad_step(coef, x, y, s1, s2) -> None:
    """Second-order sections in transposed direct form II, one per channel."""
    b0, b1, b2, a1, a2 = coef[0], coef[1], coef[2], coef[3], coef[4]
    for i in range(x.shape[0]):
        xi = x[i]
        yi = xi * b0 + s1[i]
        s1[i] = xi * b1 - yi * a1 + s2[i]
        s2[i] = xi * b2 - yi * a2
        y[i] = yi


@njit
def lqg_regulator_step(regulator, acc_abs, force) -> None:
    """:meth:`LQGRegulator.step` as a kernel: fills the desired forces (``regulator[12]``).

    Parameters
    ----------
    regulator : tuple
        :attr:`LQGRegulator.kernel`.
    acc_abs : ndarray
        Measured absolute accelerations of the regulated floors, m/s².
    force : ndarray
        Measured control forces, N.
    """
    (ad, bd, cy, dy, estimator_gain, gain, x, xp, tmp, yhat, innov, f_prev, desired,
     started) = regulator
    started[0] = _lqg_step(ad, bd, cy, dy, estimator_gain, gain, x, xp, tmp, yhat, innov,
                           f_prev, desired, started[0], acc_abs, force)


@njit
def prefilter_step(prefilter, x) -> None:
    """:meth:`AccelerationPrefilter.step` as a kernel: fills its output (``prefilter[3]``).

    Parameters
    ----------
    prefilter : tuple
        :attr:`AccelerationPrefilter.kernel`.
    x : ndarray
        The sample vector, m/s².
    """
    coef, s1, s2, out, active = prefilter
    if not active:
        out[:] = x
        return
    _biquad_step(coef, x, out, s1, s2)


#: :func:`damper_law_step`'s law kinds
_PASSIVE, _CLIPPED, _OVERDRIVEN = 0, 1, 2


@njit
def damper_law_step(law, acc_abs, force, current, out) -> None:
    """One step of a damper law (a kernel): the commands, V, into ``out``.

    Parameters
    ----------
    law : tuple
        The law's ``kernel`` (:class:`PassiveLaw`, :class:`ClippedOptimalLaw`,
        :class:`OverdrivenClippedOptimalLaw`).
    acc_abs : ndarray
        Measured absolute floor accelerations, m/s².
    force : ndarray
        Measured control forces, N.
    current : ndarray
        Measured coil currents, A.
    out : ndarray
        Filled with one command per damper, V.
    """
    kind, c, prefilter, regulator = law
    if kind == _PASSIVE:
        out[:] = c[0]
        return
    prefilter_step(prefilter, acc_abs)
    lqg_regulator_step(regulator, prefilter[3], force)
    clipped_commands(kind, c, regulator[12], force, current, out)


@njit
def clipped_commands(kind: int, c, desired, force, current, out) -> None:
    """The clipped-optimal decision (a kernel): commands, V, from the desired and measured forces.

    Parameters
    ----------
    kind : int
        Clipped-optimal (1) or overdriven clipped-optimal (2).
    c : ndarray
        ``[v_max]``, or ``[v_max, v_overdrive, v_backdrive, i_up, i_down]`` (V, A).
    desired : ndarray
        Desired control forces ``f_c``, N.
    force : ndarray
        Measured control forces, N.
    current : ndarray
        Measured coil currents, A.
    out : ndarray
        Filled with one command per damper, V.
    """
    fc = desired
    if kind == _CLIPPED:
        v_max = c[0]
        for j in range(out.shape[0]):
            f = force[j]
            out[j] = v_max if (fc[j] - f) * f > 0.0 else 0.0
        return
    v_max, v_overdrive, v_backdrive, i_up, i_down = c[0], c[1], c[2], c[3], c[4]
    for j in range(out.shape[0]):
        f = force[j]
        i = current[j]
        if (fc[j] - f) * f > 0.0:
            out[j] = v_overdrive if i < i_up else v_max
        else:
            out[j] = v_backdrive if i > i_down else 0.0


def _inert_regulator() -> tuple:
    """A regulator kernel of no size (for the laws without one: same types, one compiled signature)."""
    z2, z1 = np.zeros((0, 0)), np.zeros(0)
    return (z2, z2, z2, z2, z2, z2, z1, z1, z1, z1, z1, z1, z1, np.zeros(1, dtype=np.bool_))


def _inert_prefilter(n: int) -> tuple:
    """A pass-through prefilter kernel on ``n`` channels."""
    return (np.zeros(5), np.zeros(n), np.zeros(n), np.zeros(n), False)


class LQGRegulator:
    """A discrete LQG regulator stepped by hand: current-estimator Kalman filter + LQR.

    Built by :func:`design_lqg_regulator`. Per loop step :meth:`step` takes the
    measured absolute accelerations and control forces and returns the desired
    forces; :meth:`copy` gives an independent regulator with the same design
    (one for the hybrid run, one for its reference simulation).

    Attributes
    ----------
    gain : ndarray, shape (nf, nz)
        LQR gain on the estimated state (desired force in N = −gain·ẑ).
    estimator_gain : ndarray, shape (nz, ny)
        Current-estimator Kalman gain.
    closed_loop_poles : ndarray
        Eigenvalues of the regulated loop with the ideal force (|λ| < 1).
    estimator_poles : ndarray
        Eigenvalues of the estimator error dynamics.
    """

    def __init__(self, ad, bd, cy, dy, gain, estimator_gain, dt):
        self.ad = np.ascontiguousarray(ad)
        self.bd = np.ascontiguousarray(bd)
        self.cy = np.ascontiguousarray(cy)
        self.dy = np.ascontiguousarray(dy)
        self.gain = np.ascontiguousarray(gain)
        self.estimator_gain = np.ascontiguousarray(estimator_gain)
        self.dt = dt
        nz = ad.shape[0]
        self.closed_loop_poles = np.linalg.eigvals(ad - bd @ gain)
        self.estimator_poles = np.linalg.eigvals(ad - estimator_gain @ cy @ ad)
        self.x = np.zeros(nz)
        self._xp = np.zeros(nz)
        self._tmp = np.zeros(nz)
        self._yhat = np.zeros(cy.shape[0])
        self._innov = np.zeros(cy.shape[0])
        self._f_prev = np.zeros(bd.shape[1])
        self.desired = np.zeros(bd.shape[1])
        self._started = np.zeros(1, dtype=np.bool_)
        #: what :func:`lqg_regulator_step` takes
        self.kernel = (self.ad, self.bd, self.cy, self.dy, self.estimator_gain, self.gain, self.x,
                       self._xp, self._tmp, self._yhat, self._innov, self._f_prev, self.desired,
                       self._started)

    def reset(self) -> None:
        """Estimate at rest."""
        self.x[:] = 0.0
        self._f_prev[:] = 0.0
        self.desired[:] = 0.0
        self._started[0] = False

    def copy(self) -> "LQGRegulator":
        """An independent regulator with the same design, at rest."""
        other = copy.deepcopy(self)
        other.reset()
        return other

    def step(self, acc_abs: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One step: time update with the last force, measurement update, LQR.

        Parameters
        ----------
        acc_abs : ndarray, shape (ny,)
            Measured absolute accelerations of the regulated floors now, m/s².
        force : ndarray, shape (nf,)
            Measured control forces now, N (held over the coming step).

        Returns
        -------
        ndarray, shape (nf,)
            Desired control forces ``f_c``, N (a view, overwritten next step).
        """
        lqg_regulator_step(self.kernel, acc_abs, force)
        return self.desired


def design_lqg_regulator(model: ControlledStructure, dt: float, q_acc: float,
                         r_force: float = 1.0, force_unit_n: float = 1.0e3,
                         ground_rms: float = 1.0, band_hz: float = 20.0,
                         sensor_noise: float = 0.05) -> LQGRegulator:
    """Design the LQG regulator of the clipped-optimal laws.

    Parameters
    ----------
    model : ControlledStructure
        Whole structure, devices removed, with the force placement.
    dt : float
        Loop step, s (the regulator runs once per step, zero-order hold).
    q_acc : float
        Weight on every squared absolute floor acceleration, per (m/s²)².
    r_force : float
        Weight on every squared control force, per ``force_unit_n``².
    force_unit_n : float
        Unit of the force in the cost, N (1000: the seed's kN).
    ground_rms : float
        RMS of the band-limited white-noise ground acceleration assumed by the
        Kalman filter, m/s².
    band_hz : float
        Band of that noise, Hz (a first-order shaping filter at this corner).
    sensor_noise : float
        RMS noise of each acceleration measurement, m/s².

    Returns
    -------
    LQGRegulator

    Raises
    ------
    InputError
        For a non-positive weight or step.
    """
    for label, v in (("dt", dt), ("q_acc", q_acc), ("r_force", r_force),
                     ("ground_rms", ground_rms), ("band_hz", band_hz),
                     ("sensor_noise", sensor_noise), ("force_unit_n", force_unit_n)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"damper regulator: {label}={v!r} must be a finite number > 0")
    a, b, e, cy, dy = model.state_space()
    nz, nf = a.shape[0], b.shape[1]
    ny = cy.shape[0]
    # regulator on the structure (forces in force units), ZOH
    bu = b * force_unit_n
    sysd = ct.c2d(ct.ss(a, np.hstack([bu, e]), cy, np.hstack([dy * force_unit_n, np.zeros((ny, 1))])),
                  dt, method="zoh")
    ad = np.asarray(sysd.A)
    bd_u = np.asarray(sysd.B)[:, :nf]
    ed = np.asarray(sysd.B)[:, nf:]
    du = dy * force_unit_n
    q = q_acc * np.eye(ny)
    qz = cy.T @ q @ cy
    nzf = cy.T @ q @ du
    rr = r_force * np.eye(nf) + du.T @ q @ du
    k_u, _, _ = ct.dlqr(ad, bd_u, 0.5 * (qz + qz.T), 0.5 * (rr + rr.T), nzf)
    gain = np.asarray(k_u) * force_unit_n            # desired force in N
    # Kalman filter: structure + first-order shaping filter of the ground noise
    wc = 2.0 * math.pi * band_hz
    ph = math.exp(-wc * dt)
    a_aug = np.block([[ad, ed], [np.zeros((1, nz)), np.array([[ph]])]])
    g_aug = np.zeros((nz + 1, 1))
    g_aug[nz, 0] = 1.0
    c_aug = np.hstack([cy, np.zeros((ny, 1))])
    qn = np.array([[ground_rms ** 2 * (1.0 - ph * ph)]])     # stationary RMS = ground_rms
    rn = sensor_noise ** 2 * np.eye(ny)
    _, p_cov, _ = ct.dlqe(a_aug, g_aug, c_aug, qn, rn)
    m_gain = p_cov @ c_aug.T @ np.linalg.inv(c_aug @ p_cov @ c_aug.T + rn)
    b_aug = np.vstack([bd_u / force_unit_n, np.zeros((1, nf))])
    k_aug = np.hstack([gain, np.zeros((nf, 1))])
    reg = LQGRegulator(a_aug, b_aug, c_aug, dy, k_aug, m_gain, dt)
    if np.max(np.abs(reg.closed_loop_poles)) >= 1.0 or np.max(np.abs(reg.estimator_poles)) >= 1.0:
        raise InputError("damper regulator: the LQG design is not stable; check q_acc and the model")
    return reg


class AccelerationPrefilter:
    """Second-order Butterworth low-pass on a vector of acceleration measurements.

    What a damper controller's data acquisition does before the estimator:
    only the band the regulator was designed for (20 Hz) is passed on.

    Parameters
    ----------
    n : int
        Number of channels.
    cutoff_hz : float
        Corner frequency, Hz (0: no filtering).
    dt : float
        Sample interval, s.
    """

    def __init__(self, n: int, cutoff_hz: float, dt: float) -> None:
        from scipy import signal
        self.n, self.cutoff_hz, self.dt = int(n), float(cutoff_hz), float(dt)
        self.active = cutoff_hz > 0
        if self.active:
            if not cutoff_hz < 0.5 / dt:
                raise InputError(f"acceleration prefilter: cutoff {cutoff_hz!r} Hz must be below "
                                 f"the Nyquist frequency {0.5 / dt:g} Hz")
            b, a = signal.butter(2, cutoff_hz, fs=1.0 / dt)
            self._b, self._a = [float(v) for v in b], [float(v) for v in a]
            self._coef = np.array([self._b[0], self._b[1], self._b[2], self._a[1], self._a[2]])
        else:
            self._coef = np.zeros(5)
        self._s1 = np.zeros(self.n)
        self._s2 = np.zeros(self.n)
        self.out = np.zeros(self.n)
        self._tmp = np.zeros(self.n)
        #: what :func:`prefilter_step` takes
        self.kernel = (self._coef, self._s1, self._s2, self.out, bool(self.active))

    def reset(self) -> None:
        """Zero state."""
        self._s1[:] = 0.0
        self._s2[:] = 0.0

    def copy(self) -> "AccelerationPrefilter":
        """A new filter with the same design, at rest."""
        return AccelerationPrefilter(self.n, self.cutoff_hz, self.dt)

    def step(self, x: np.ndarray) -> np.ndarray:
        """Filter one sample vector; returns :attr:`out` (a view, overwritten next step)."""
        prefilter_step(self.kernel, x)
        return self.out


class PassiveLaw:
    """A constant command (passive-on: the maximum operational voltage; passive-off: 0 V).

    Parameters
    ----------
    volts : float
        Command held on every damper, V.
    name : str
        ``passive-on`` or ``passive-off``.
    """

    regulator = None

    def __init__(self, volts: float, name: str = "passive-on") -> None:
        self.volts = float(volts)
        self.name = name
        #: what :func:`damper_law_step` takes (any number of dampers)
        self.kernel = (_PASSIVE, np.array([self.volts]), _inert_prefilter(0), _inert_regulator())

    def reset(self) -> None:
        """Nothing to reset."""

    def copy(self) -> "PassiveLaw":
        """An independent law (the same constant)."""
        return PassiveLaw(self.volts, self.name)

    def step(self, acc_abs, force, current, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (one command per damper, V) and return it."""
        damper_law_step(self.kernel, acc_abs, force, current, out)
        return out

    @property
    def desired(self):
        """No desired force: None."""
        return None


class ClippedOptimalLaw:
    """Clipped-optimal control: ``v = V_max·H((f_c − f)·f)`` (Dyke et al. 1996).

    Parameters
    ----------
    regulator : LQGRegulator
        Gives the desired forces ``f_c``.
    v_max : float
        Maximum operational command, V.
    """

    name = "clipped-optimal"

    def __init__(self, regulator: LQGRegulator, v_max: float,
                 prefilter: AccelerationPrefilter | None = None) -> None:
        self.regulator = regulator
        self.v_max = float(v_max)
        self.prefilter = prefilter
        self._kind = _CLIPPED
        self._c = np.array([self.v_max])      # the decision's settings, fixed at construction

    @property
    def kernel(self):
        """What :func:`damper_law_step` takes; None when the regulator is not an :class:`LQGRegulator`."""
        reg = self.regulator
        if not isinstance(reg, LQGRegulator):
            return None
        pre = (self.prefilter.kernel if self.prefilter is not None
               else _inert_prefilter(reg.cy.shape[0]))
        return (self._kind, self._c, pre, reg.kernel)

    def reset(self) -> None:
        """Regulator (and prefilter) at rest."""
        self.regulator.reset()
        if self.prefilter is not None:
            self.prefilter.reset()

    def copy(self) -> "ClippedOptimalLaw":
        """An independent law with the same regulator design."""
        return type(self)(self.regulator.copy(), self.v_max,
                          None if self.prefilter is None else self.prefilter.copy())

    @property
    def desired(self) -> np.ndarray:
        """The last desired forces, N."""
        return self.regulator.desired

    def step(self, acc_abs, force, current, out: np.ndarray) -> np.ndarray:
        """Commands (V) from the measured accelerations (m/s²), forces (N), currents (A)."""
        if self.prefilter is not None:
            acc_abs = self.prefilter.step(acc_abs)
        fc = self.regulator.step(acc_abs, force)
        clipped_commands(self._kind, self._c, fc, force, current, out)
        return out


class OverdrivenClippedOptimalLaw(ClippedOptimalLaw):
    """Clipped-optimal decision with overdriving and backdriving of the current (Friedman & Dyke 2013).

    When the force should grow, the command is ``v_overdrive`` while the coil
    current is below ``on_fraction·i_on`` (``i_on``: the operating current of
    ``v_max``) and ``v_max`` after; when it should fall, ``v_backdrive``
    (negative) while the coil current is above ``off_fraction·i_on``, then
    zero. The switch-over fractions *(choice, 0.5)* stop the overdriving and
    backdriving early enough that the current driver's own lag does not carry
    the coil current past its target: with the default driver and coil the
    current reaches 90 % of a step in ≈ 30 ms instead of ≈ 110 ms, with under
    3 % overshoot and under 0.1 A of negative undershoot.

    Parameters
    ----------
    regulator : LQGRegulator
    v_max : float
        Maximum operational command, V.
    v_overdrive : float
        Overdriving command, V (> v_max).
    v_backdrive : float
        Backdriving command, V (< 0).
    i_on : float
        Operating current reached with ``v_max``, A.
    on_fraction, off_fraction : float
        Overdriving stops at ``on_fraction·i_on``, backdriving at
        ``off_fraction·i_on``.
    prefilter : AccelerationPrefilter, optional
        Low-pass on the accelerations before the regulator.
    """

    name = "overdriven-clipped-optimal"

    def __init__(self, regulator: LQGRegulator, v_max: float, v_overdrive: float,
                 v_backdrive: float, i_on: float, on_fraction: float = 0.5,
                 off_fraction: float = 0.5,
                 prefilter: AccelerationPrefilter | None = None) -> None:
        super().__init__(regulator, v_max, prefilter)
        if not v_overdrive >= v_max:
            raise InputError(f"overdriven clipped-optimal: v_overdrive {v_overdrive!r} V must be "
                             f">= v_max {v_max!r} V")
        if not v_backdrive <= 0:
            raise InputError(f"overdriven clipped-optimal: v_backdrive {v_backdrive!r} V must be <= 0")
        self.v_overdrive = float(v_overdrive)
        self.v_backdrive = float(v_backdrive)
        for label, v in (("on_fraction", on_fraction), ("off_fraction", off_fraction)):
            if not 0.0 <= v <= 1.0:
                raise InputError(f"overdriven clipped-optimal: {label} {v!r} must lie in [0, 1]")
        self.i_on = float(i_on)
        self.on_fraction = float(on_fraction)
        self.off_fraction = float(off_fraction)
        self._kind = _OVERDRIVEN
        self._c = np.array([self.v_max, self.v_overdrive, self.v_backdrive,
                            self.on_fraction * self.i_on, self.off_fraction * self.i_on])

    def copy(self) -> "OverdrivenClippedOptimalLaw":
        """An independent law with the same regulator design."""
        return type(self)(self.regulator.copy(), self.v_max, self.v_overdrive, self.v_backdrive,
                          self.i_on, self.on_fraction, self.off_fraction,
                          None if self.prefilter is None else self.prefilter.copy())

def make_damper_law(name: str, regulator: LQGRegulator | None, v_max: float,
                    v_overdrive: float = 7.5, v_backdrive: float = -7.5,
                    i_on: float | None = None, on_fraction: float = 0.5,
                    off_fraction: float = 0.5,
                    prefilter: AccelerationPrefilter | None = None):
    """The damper law ``name`` (one of :data:`DAMPER_LAWS`).

    Parameters
    ----------
    name : str
    regulator : LQGRegulator or None
        Needed by the clipped-optimal laws.
    v_max, v_overdrive, v_backdrive : float
        Commands, V.
    i_on : float, optional
        Operating current of ODCOC, A (default ``v_max`` × 1 A/V).
    on_fraction, off_fraction : float
        ODCOC switch-over currents as fractions of ``i_on``.
    prefilter : AccelerationPrefilter, optional
        Low-pass on the accelerations before the regulator (clipped-optimal laws).

    Returns
    -------
    PassiveLaw, ClippedOptimalLaw or OverdrivenClippedOptimalLaw
    """
    if name == "passive-on":
        return PassiveLaw(v_max, name)
    if name == "passive-off":
        return PassiveLaw(0.0, name)
    if name not in DAMPER_LAWS:
        raise InputError(f"damper.control={name!r}: expected one of {', '.join(DAMPER_LAWS)}")
    if regulator is None:
        raise InputError(f"damper law {name!r} needs an LQG regulator")
    if name == "clipped-optimal":
        return ClippedOptimalLaw(regulator, v_max, prefilter)
    return OverdrivenClippedOptimalLaw(regulator, v_max, v_overdrive, v_backdrive,
                                       v_max if i_on is None else i_on, on_fraction, off_fraction,
                                       prefilter)


def lqr_band_limited_check(model: ControlledStructure, regulator: LQGRegulator,
                           duration_s: float = 30.0, rms: float = 1.0, band_hz: float = 20.0,
                           seed: int = 0) -> dict:
    """The regulator with ideal actuators under a band-limited white-noise ground motion.

    The seed chose its weights by simulating the design with a 20-Hz
    band-limited white noise; this is that check: RMS absolute floor
    accelerations with the LQG-controlled ideal forces, against uncontrolled.

    Parameters
    ----------
    model : ControlledStructure
    regulator : LQGRegulator
        Designed for ``model`` (its copy is used).
    duration_s : float
        Length of the noise, s.
    rms : float
        RMS of the ground acceleration, m/s².
    band_hz : float
        Band of the noise, Hz.
    seed : int
        Noise seed.

    Returns
    -------
    dict
        ``{"rms_acc_ratio": max RMS acceleration controlled / uncontrolled,
        "peak_force_n": largest ideal force}``.
    """
    from vlab.identification import band_limited_noise
    dt = regulator.dt
    n = int(round(duration_s / dt))
    ug = band_limited_noise(n, dt, band_hz, rms=rms, seed=seed)
    a, b, e, cy, dy = model.state_space()
    nf = b.shape[1]
    sysd = ct.c2d(ct.ss(a, np.hstack([b, e]), cy, np.hstack([dy, np.zeros((cy.shape[0], 1))])), dt)
    ad, bd = np.asarray(sysd.A), np.asarray(sysd.B)
    reg = regulator.copy()
    z = np.zeros(a.shape[0])
    zu = np.zeros(a.shape[0])
    f = np.zeros(nf)
    acc_c = np.zeros((n, cy.shape[0]))
    acc_u = np.zeros((n, cy.shape[0]))
    fmax = 0.0
    for k in range(n):
        y = cy @ z + dy @ f
        acc_c[k] = y
        acc_u[k] = cy @ zu
        f = reg.step(y, f).copy()
        fmax = max(fmax, float(np.max(np.abs(f))))
        z = ad @ z + bd @ np.concatenate([f, [ug[k]]])
        zu = ad @ zu + bd[:, nf:] @ [ug[k]]
    r_c = np.sqrt(np.mean(acc_c ** 2, axis=0)).max()
    r_u = np.sqrt(np.mean(acc_u ** 2, axis=0)).max()
    return {"rms_acc_ratio": float(r_c / r_u), "peak_force_n": fmax}

