"""Delay-dependent stability of a hybrid partition, predicted before lab time.

A real-time hybrid simulation splits a structure into a numerical part,
solved on the computer, and a physical part, loaded by actuators. The
actuator's delay τ closes the loop between them with ``e^{−sτ}``; past a
critical delay the hybrid system is unstable even though both parts are
stable on their own. This module computes that critical delay
(METHODS.md, "Stability before lab time"):

* :func:`critical_delay_sdof` — the closed form for
  ``m ẍ + c ẋ + k_N x + k_E x(t − τ) = 0``;
* :func:`critical_delay_interface` — any linear numerical part
  ``D_N(s) = M_N s² + C_N s + K_N`` coupled at one or several DOFs to
  physical impedances ``z(s)``;
* :func:`monte_carlo` — the spread of the critical delay under parameter
  uncertainty (Maghareh et al. 2017's predictive stability indicator);
* :func:`simulate_delayed_interface` — a time-domain simulation of the
  delayed partition, to see the instability rather than predict it.

Units: SI throughout (kg, N/m, N·s/m, s); frequencies in rad/s where named
``omega`` and in Hz where named ``f``/``*_hz``.

Sign convention of the partition: the numerical part obeys
``M_N ẍ + C_N ẋ + K_N x = F − P f_exp`` with ``P`` selecting the interface
DOFs and ``f_exp = Z(s) x_I`` the force the specimen returns. A pure delay
anywhere in the loop — on the displacement imposed on the specimen or on the
force measured from it — gives the same loop gain ``Z H e^{−sτ}`` (for one
interface, or for several with the same delay on every channel), hence the
same critical delay.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from scipy import linalg, optimize

from vlab.errors import InputError

__all__ = [
    "critical_delay_sdof",
    "critical_delay_interface",
    "impedance",
    "loop_gain",
    "modal_damping_matrix",
    "simulate_delayed_interface",
    "growth_rate",
    "MonteCarloSummary",
    "monte_carlo",
    "normal",
    "uniform",
]

_TWO_PI = 2 * np.pi


# ---------------------------------------------------------------------------
# SDOF closed form
# ---------------------------------------------------------------------------
def critical_delay_sdof(m: float, c: float, k_num: float, k_exp: float) -> tuple[float, float]:
    """Critical delay of ``m ẍ + c ẋ + k_N x + k_E x(t − τ) = 0``.

    Substituting ``s = jω`` gives ``e^{−jωτ} = (mω² − k_N − jcω)/k_E``; its
    modulus is 1 where ``m²ω⁴ + (c² − 2 m k_N) ω² + (k_N² − k_E²) = 0``. At each
    positive root ``ω`` the smallest non-negative delay making the phase right
    is ``τ = θ/ω`` with ``θ = −arg((mω² − k_N − jcω)/k_E)`` taken in [0, 2π) —
    ``arccos((mω² − k_N)/k_E)`` when ``c, k_E > 0``. The critical delay is the
    smallest such τ over the roots.

    Parameters
    ----------
    m : float
        Mass, kg (> 0).
    c : float
        Viscous damping, N·s/m.
    k_num : float
        Stiffness acting without delay (numerical side), N/m.
    k_exp : float
        Stiffness acting through the delay (physical side), N/m.

    Returns
    -------
    tau_cr : float
        Critical delay, s; ``inf`` when no crossing exists (stable for every
        delay, possible only when ``|k_E| < k_N``); 0 when the system is not
        asymptotically stable even without delay.
    omega_cr : float
        Crossing frequency, rad/s (``nan`` when ``tau_cr`` is ``inf``).

    Notes
    -----
    For small delays ``x(t − τ) ≈ x − τ ẋ``: the delay acts as a negative
    damping ``k_E τ``, so ``τ_cr ≈ c/k_E`` (Horiuchi) when ``c`` is small.
    """
    m, c, kn, ke = (float(v) for v in (m, c, k_num, k_exp))
    if not m > 0:
        raise InputError(f"m={m} kg; must be > 0")
    if c < 0 or kn + ke <= 0:
        warnings.warn(f"critical_delay_sdof: c={c} N·s/m, k_N + k_E = {kn + ke} N/m: "
                      "not stable even without delay", RuntimeWarning, stacklevel=2)
        return 0.0, float(np.sqrt(max(kn + ke, 0.0) / m))
    if ke == 0:
        return float("inf"), float("nan")
    roots = np.roots([m * m, c * c - 2 * m * kn, kn * kn - ke * ke])
    best = (float("inf"), float("nan"))
    for r in roots:
        if abs(r.imag) > 1e-9 * max(abs(r), 1.0) or r.real <= 0:
            continue
        w = float(np.sqrt(r.real))
        theta = np.mod(-np.angle((m * w * w - kn - 1j * c * w) / ke), _TWO_PI)
        tau = theta / w
        if tau < best[0]:
            best = (float(tau), w)
    return best


# ---------------------------------------------------------------------------
# General interface
# ---------------------------------------------------------------------------
def impedance(m: float = 0.0, c: float = 0.0, k: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """Impedance ``z(s) = m s² + c s + k`` of a linear physical specimen.

    Parameters
    ----------
    m, c, k : float
        Mass (kg), damping (N·s/m) and stiffness (N/m) of the specimen.

    Returns
    -------
    callable
        ``z(s)`` for complex ``s`` (rad/s, scalar or array), N/m. The callable
        carries ``.mck = (m, c, k)`` so that exact checks can use it.
    """
    m, c, k = float(m), float(c), float(k)

    def z(s):
        s = np.asarray(s, dtype=complex)
        return (m * s + c) * s + k

    z.mck = (m, c, k)  # type: ignore[attr-defined]
    return z


def modal_damping_matrix(M: np.ndarray, K: np.ndarray, zeta) -> np.ndarray:
    """Classical damping matrix with given modal damping ratios.

    ``C = M Φ diag(2 ζ_r ω_r) Φᵀ M`` with ``Φ`` mass-normalised modes of
    ``K φ = ω² M φ``.

    Parameters
    ----------
    M, K : ndarray, shape (n, n)
        Mass (kg) and stiffness (N/m) matrices, symmetric, ``M`` positive
        definite.
    zeta : float or array_like, shape (n,)
        Damping ratio of every mode (one value) or of each mode in order of
        increasing frequency.

    Returns
    -------
    ndarray, shape (n, n)
        Damping matrix, N·s/m.
    """
    M = np.atleast_2d(np.asarray(M, float))
    K = np.atleast_2d(np.asarray(K, float))
    w2, phi = linalg.eigh(K, M)
    if np.any(w2 <= 0):
        raise InputError(f"K has non-positive modal stiffness {w2.min():.4g} (N/m per kg); "
                         "modal damping needs a positive-definite K")
    z = np.broadcast_to(np.asarray(zeta, float), w2.shape)
    return M @ phi @ np.diag(2 * z * np.sqrt(w2)) @ phi.T @ M


def _as_matrices(M_N, C_N, K_N):
    mats = [np.atleast_2d(np.asarray(A, float)) for A in (M_N, C_N, K_N)]
    n = mats[0].shape[0]
    for name, A in zip(("M_N", "C_N", "K_N"), mats):
        if A.shape != (n, n):
            raise InputError(f"{name} has shape {A.shape}; expected ({n}, {n}) like M_N")
    return mats


def _dofs(dof, n: int) -> list[int]:
    dofs = [int(dof)] if np.isscalar(dof) else [int(d) for d in dof]
    if not dofs or len(set(dofs)) != len(dofs) or any(not 0 <= d < n for d in dofs):
        raise InputError(f"interface dof {dof}; need distinct indices in 0..{n - 1}")
    return dofs


def _is_mck(zi) -> bool:
    return (isinstance(zi, (tuple, list)) and len(zi) == 3
            and all(np.isscalar(v) for v in zi))


def _items(z, k: int):
    """The list of k per-DOF impedance items, or None for a matrix-valued callable."""
    if k == 1:
        if isinstance(z, (list, tuple)) and len(z) == 1:
            return [z[0]]
        return [z]
    if isinstance(z, (list, tuple)) and len(z) == k:
        return list(z)
    if callable(z):
        return None
    raise InputError(f"for {k} interface DOFs give z as a list of {k} impedances or a "
                     f"callable returning (len(s), {k}, {k}) arrays")


def _z_matrix(z, k: int) -> Callable[[np.ndarray], np.ndarray]:
    """Return Zfun(s_array) -> array (len(s), k, k)."""

    def one(zi):
        if _is_mck(zi):
            zi = impedance(*zi)
        elif np.isscalar(zi):
            zi = impedance(k=float(zi))
        if not callable(zi):
            raise InputError(f"impedance {zi!r}: give a callable z(s), a number (N/m) or "
                             "an (m, c, k) tuple")

        def ev(s):
            try:
                v = np.asarray(zi(s), dtype=complex)
                return np.broadcast_to(v, s.shape).copy()
            except Exception:  # a scalar-only callable
                return np.array([complex(zi(si)) for si in s])

        return ev

    items = _items(z, k)
    if items is not None:
        evs = [one(zi) for zi in items]

        def Zd(s):
            out = np.zeros((s.size, k, k), dtype=complex)
            for i, ev in enumerate(evs):
                out[:, i, i] = ev(s)
            return out

        return Zd

    def Zm(s):
        try:
            v = np.asarray(z(s), dtype=complex)
        except Exception:  # a scalar-only callable
            v = None
        if v is not None and v.shape == (k, k) and s.size == 1:
            v = v[None]
        if v is None or v.shape != (s.size, k, k):
            v = np.array([np.asarray(z(si), dtype=complex) for si in s])
        if v.shape != (s.size, k, k):
            raise InputError(f"z(s) returned shape {v.shape[1:]} per frequency; expected "
                             f"({k}, {k})")
        return v

    return Zm


def _mck_of(z, k: int):
    """Return (Me, Ce, Ke) k×k if every impedance is a known polynomial, else None."""
    items = _items(z, k)
    if items is None:
        return None
    mck = []
    for zi in items:
        if _is_mck(zi):
            mck.append(tuple(float(v) for v in zi))
        elif np.isscalar(zi):
            mck.append((0.0, 0.0, float(zi)))
        elif hasattr(zi, "mck"):
            mck.append(tuple(zi.mck))
        else:
            return None
    a = np.array(mck)
    return np.diag(a[:, 0]), np.diag(a[:, 1]), np.diag(a[:, 2])


def _quadratic_eigs(M, C, K) -> np.ndarray:
    """Finite eigenvalues of det(M s² + C s + K) = 0 (rad/s)."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    ev = linalg.eigvals(A, B)
    return ev[np.isfinite(ev)]


def _receptance(M, C, K, dofs, s: np.ndarray) -> np.ndarray:
    """H_I(s) = P^T D_N(s)^{-1} P, shape (len(s), k, k)."""
    D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
    n = M.shape[0]
    E = np.zeros((n, len(dofs)))
    E[dofs, np.arange(len(dofs))] = 1.0
    X = np.linalg.solve(D, np.broadcast_to(E, (s.size, n, len(dofs))))
    return X[:, dofs, :]


def loop_gain(M_N, C_N, K_N, dof, z, freq_hz) -> np.ndarray:
    """Delay-free loop gain ``Z(jω) H_I(jω)`` of a partition.

    Parameters
    ----------
    M_N, C_N, K_N : array_like, shape (n, n)
        Numerical part: mass (kg), damping (N·s/m), stiffness (N/m).
    dof : int or sequence of int
        Interface DOF index (0-based) or indices.
    z : callable, number, (m, c, k) tuple, or a list of these
        Physical impedance at the interface(s), N/m (see
        :func:`critical_delay_interface`).
    freq_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    ndarray
        Shape ``(nf,)`` for one interface DOF, ``(nf, k, k)`` for ``k`` DOFs.
    """
    M, C, K = _as_matrices(M_N, C_N, K_N)
    dofs = _dofs(dof, M.shape[0])
    s = 2j * np.pi * np.asarray(freq_hz, float).ravel()
    G = _z_matrix(z, len(dofs))(s) @ _receptance(M, C, K, dofs, s)
    return G[:, 0, 0] if np.isscalar(dof) else G


def critical_delay_interface(M_N, C_N, K_N, dof, z, omega_max: float | None = None,
                             omega_min: float | None = None, n_grid: int = 20000,
                             return_all: bool = False):
    """Critical pure delay of a linear partition coupled at one or more DOFs.

    One interface DOF ``i``: with ``H(s) = [D_N(s)⁻¹]_ii`` and ``L = z H``, a root
    of ``1 + L(s) e^{−sτ} = 0`` sits on the imaginary axis at ``s = jω`` when
    ``|L(jω)| = 1`` and ``e^{−jωτ} = −1/L(jω)``, i.e. ``τ = θ/ω`` with
    ``θ = −arg(−1/L(jω))`` taken in [0, 2π) (then ``θ + 2πq`` for q = 1, 2, …
    give the later crossings at the same ω). The critical delay is the
    smallest such τ over all crossing frequencies: the first imaginary-axis
    crossing as τ grows from 0, provided the partition is stable at τ = 0
    (checked, see Notes).

    Several interface DOFs with the same delay on every channel:
    ``det(I + Z H_I e^{−jωτ}) = 0`` with ``H_I`` the interface block of
    ``D_N⁻¹`` holds iff ``e^{−jωτ} = −1/λ`` for an eigenvalue ``λ(ω)`` of
    ``Z H_I``; so the crossings are where some ``|λ(ω)| = 1`` and τ follows
    from that eigenvalue's angle as above (eigenvalue-crossing search).

    The crossings are found as sign changes of ``Π_r (|λ_r(ω)| − 1)`` (which
    needs no eigenvalue tracking) on a log-spaced grid refined around every
    pole and every interface anti-resonance of the numerical part, then
    polished with Brent's method.

    Parameters
    ----------
    M_N, C_N, K_N : array_like, shape (n, n)
        Numerical part: mass (kg), damping (N·s/m), stiffness (N/m).
    dof : int or sequence of int
        Interface DOF index (0-based) or indices.
    z : callable, number, (m, c, k) tuple, or a list of these
        Physical impedance ``z(s)`` (force per displacement, N/m) at the
        interface: a callable of complex ``s`` (rad/s; vectorised or not), a
        stiffness (N/m), or ``(m_e, c_e, k_e)`` meaning
        ``m_e s² + c_e s + k_e``. For several DOFs a list (diagonal ``Z``) or
        a callable returning ``(len(s), k, k)`` arrays.
    omega_max : float, optional
        Highest frequency searched, rad/s. Default: 20 × the largest
        natural frequency of the numerical part (at least 100 rad/s).
    omega_min : float, optional
        Lowest frequency searched, rad/s. Default: 1e-3 × the smallest.
    n_grid : int
        Points of the base log-spaced grid.
    return_all : bool
        Also return every crossing as a list of ``(tau_s, f_hz)`` pairs.

    Returns
    -------
    tau_cr : float
        Critical delay, s (``inf`` if no crossing in the band; 0 when the
        partition is unstable at zero delay or, for a physical mass, when
        ``|L(j∞)| ≥ 1`` so that any delay destabilises the neutral loop).
    f_cr_hz : float
        Frequency of the critical crossing, Hz (``nan`` when none).
    crossings : list of (float, float)
        Only with ``return_all``.

    Notes
    -----
    Zero-delay stability is checked exactly (quadratic eigenvalues of the
    assembled system) when every impedance is a number, an ``(m, c, k)``
    tuple or made by :func:`impedance`; for other callables by the
    argument principle on ``det(I + Z H_I)`` along the imaginary axis,
    assuming ``z`` itself has no right-half-plane poles. Either failure
    issues a :class:`RuntimeWarning` and returns τ = 0.
    """
    M, C, K = _as_matrices(M_N, C_N, K_N)
    n = M.shape[0]
    dofs = _dofs(dof, n)
    k = len(dofs)
    Zf = _z_matrix(z, k)

    poles = _quadratic_eigs(M, C, K)
    wn = np.abs(poles)
    wn = wn[wn > 0]
    if wn.size == 0:
        wn = np.array([1.0])
    w_hi = float(omega_max) if omega_max is not None else max(20 * wn.max(), 100.0)
    w_lo = float(omega_min) if omega_min is not None else 1e-3 * wn.min()
    if not 0 < w_lo < w_hi:
        raise InputError(f"frequency band {w_lo}..{w_hi} rad/s; need 0 < omega_min < omega_max")

    # Special frequencies: poles of the numerical part and anti-resonances of
    # H_ii (poles of the part with the interface DOFs clamped).
    specials = [poles]
    free = [j for j in range(n) if j not in dofs]
    if free:
        ix = np.ix_(free, free)
        specials.append(_quadratic_eigs(M[ix], C[ix], K[ix]))
    grid = [np.geomspace(w_lo, w_hi, int(n_grid))]
    for p in np.concatenate(specials):
        wd, sig = abs(p.imag), abs(p.real)
        if wd <= 0 or not w_lo < wd < w_hi:
            continue
        half = max(8 * sig, 1e-3 * wd)
        # An even count keeps the (possibly undamped) pole itself off the grid.
        grid.append(np.linspace(max(w_lo, wd - half), min(w_hi, wd + half), 400))
    w = np.unique(np.concatenate(grid))

    def eigs(wv: np.ndarray) -> np.ndarray:
        s = 1j * np.atleast_1d(wv)
        G = Zf(s) @ _receptance(M, C, K, dofs, s)
        return G[:, 0, :1] if k == 1 else np.linalg.eigvals(G)

    def g(wv):
        lam = eigs(wv)
        return np.prod(np.abs(lam) - 1.0, axis=1)

    # Neutral-type check: |λ| at very high frequency (physical mass).
    lam_inf = np.abs(eigs(np.array([1e4 * w_hi])))[0]
    if np.any(lam_inf >= 1.0):
        warnings.warn(f"critical_delay_interface: |Z H| -> {lam_inf.max():.4g} >= 1 at high "
                      "frequency (physical mass too large against the numerical mass): any "
                      "delay destabilises the loop", RuntimeWarning, stacklevel=2)
        return (0.0, float("nan"), []) if return_all else (0.0, float("nan"))

    # Zero-delay stability.
    n_rhp = _zero_delay_unstable(M, C, K, dofs, z, k, Zf, poles, w)
    if n_rhp:
        warnings.warn(f"critical_delay_interface: the partition has {n_rhp} unstable root(s) "
                      "already at zero delay", RuntimeWarning, stacklevel=2)
        return (0.0, float("nan"), []) if return_all else (0.0, float("nan"))

    gv = g(w)
    crossings = []
    sign = np.sign(gv)
    idx = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
    exact = np.nonzero(gv == 0)[0]
    roots = [w[i] for i in exact]
    for i in idx:
        roots.append(optimize.brentq(lambda x: g(np.array([x]))[0], w[i], w[i + 1],
                                     xtol=1e-12 * w[i], rtol=4 * np.finfo(float).eps))
    for wr in roots:
        lam = eigs(np.array([wr]))[0]
        r = int(np.argmin(np.abs(np.abs(lam) - 1.0)))
        theta = float(np.mod(-np.angle(-1.0 / lam[r]), _TWO_PI))
        if theta > _TWO_PI - 1e-12:
            theta = 0.0
        crossings.append((theta / wr, wr / _TWO_PI))
    crossings.sort()
    if not crossings:
        out = (float("inf"), float("nan"))
    else:
        out = (float(crossings[0][0]), float(crossings[0][1]))
    return (*out, crossings) if return_all else out


def _zero_delay_unstable(M, C, K, dofs, z, k, Zf, poles, w) -> int:
    """Number of right-half-plane roots of the assembled partition at τ = 0."""
    mck = _mck_of(z, k)
    if mck is not None:
        P = np.zeros((M.shape[0], k))
        P[dofs, np.arange(k)] = 1.0
        Me, Ce, Ke = (P @ A @ P.T for A in mck)
        ev = _quadratic_eigs(M + Me, C + Ce, K + Ke)
        scale = max(np.abs(ev).max(initial=0.0), 1.0)
        return int(np.sum(ev.real > -1e-12 * scale))
    # Argument principle: det(I + G(jω)) for ω from 0+ to "∞"; by conjugate
    # symmetry the winding over the whole axis is twice the arg change / 2π.
    # The grid is bisected wherever the phase moves by more than 0.2 rad per
    # interval, so lightly damped closed-loop roots are not stepped over.
    def F(wv):
        s = 1j * wv
        return np.linalg.det(np.eye(k)[None] + Zf(s) @ _receptance(M, C, K, dofs, s))

    wf = np.concatenate([w, np.geomspace(w[-1], 1e4 * w[-1], 200)[1:]])
    Fv = F(wf)
    for _ in range(12):
        dang = np.abs(np.angle(Fv[1:] / Fv[:-1]))
        bad = np.nonzero(dang > 0.2)[0]
        if bad.size == 0:
            break
        new_w = (wf[bad, None] + (wf[bad + 1] - wf[bad])[:, None]
                 * np.linspace(0, 1, 9)[None, 1:-1]).ravel()
        wf = np.concatenate([wf, new_w])
        order = np.argsort(wf)
        wf = wf[order]
        Fv = np.concatenate([Fv, F(new_w)])[order]
    dphi = np.sum(np.angle(Fv[1:] / Fv[:-1]))
    # Going up the imaginary axis (the D contour, clockwise): clockwise
    # encirclements N = −Δarg/2π and the closed loop has Z = N + P roots in
    # the right half-plane, P those of the open loop (poles of D_N⁻¹).
    n_cw = -int(np.round(2 * dphi / _TWO_PI))
    p_rhp = int(np.sum(poles.real > 0))
    return max(n_cw + p_rhp, 0)


# ---------------------------------------------------------------------------
# Time-domain check
# ---------------------------------------------------------------------------
def simulate_delayed_interface(M_N, C_N, K_N, dof, m_e, c_e, k_e, tau: float,
                               t_end: float, x0=None, steps_per_delay: int = 16,
                               dt_max: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Free response of a partition whose specimen sees a delayed displacement.

    ``M_N ẍ + C_N ẋ + K_N x = −P f(t)``, ``f = m_e ẍ_I(t−τ) + c_e ẋ_I(t−τ) +
    k_e x_I(t−τ)`` (a neutral delay equation when ``m_e ≠ 0``). The step ``h``
    divides τ exactly (at least ``steps_per_delay`` steps per delay), so the
    delayed state is read from stored samples without interpolation; the
    numerical part is advanced exactly (matrix exponential) with the delayed
    force held first-order (linear) over each step — an O(h²) method of steps.
    Before t = 0 the structure rests at ``x0``.

    Parameters
    ----------
    M_N, C_N, K_N : array_like, shape (n, n)
        Numerical part: mass (kg), damping (N·s/m), stiffness (N/m).
    dof : int or sequence of int
        Interface DOF(s), 0-based.
    m_e, c_e, k_e : float or array_like
        Specimen mass (kg), damping (N·s/m), stiffness (N/m) at each interface
        DOF.
    tau : float
        Delay, s (> 0).
    t_end : float
        Duration, s.
    x0 : array_like, shape (n,), optional
        Initial displacement, m (default: 1 mm at the first interface DOF).
    steps_per_delay : int
        Minimum steps per delay.
    dt_max : float, optional
        Largest step, s (default: a 50th of the shortest natural period of
        the assembled structure).

    Returns
    -------
    t : ndarray, shape (nt,)
        Times, s.
    x : ndarray, shape (nt, n)
        Displacements, m.
    """
    M, C, K = _as_matrices(M_N, C_N, K_N)
    n = M.shape[0]
    dofs = _dofs(dof, n)
    k = len(dofs)
    me = np.broadcast_to(np.asarray(m_e, float), (k,))
    ce = np.broadcast_to(np.asarray(c_e, float), (k,))
    ke = np.broadcast_to(np.asarray(k_e, float), (k,))
    if not tau > 0 or not t_end > 0:
        raise InputError(f"tau={tau} s, t_end={t_end} s; both must be > 0")
    P = np.zeros((n, k))
    P[dofs, np.arange(k)] = 1.0
    if dt_max is None:
        ev = _quadratic_eigs(M + P @ np.diag(me) @ P.T, C + P @ np.diag(ce) @ P.T,
                             K + P @ np.diag(ke) @ P.T)
        dt_max = _TWO_PI / max(np.abs(ev).max(initial=1.0), 1e-9) / 50
    N = max(int(steps_per_delay), int(np.ceil(tau / dt_max)))
    h = tau / N
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, k)), -Minv @ P])
    big = np.zeros((2 * n + 2 * k, 2 * n + 2 * k))
    big[:2 * n, :2 * n] = A * h
    big[:2 * n, 2 * n:2 * n + k] = B * h
    big[2 * n:2 * n + k, 2 * n + k:] = np.eye(k)
    E = linalg.expm(big)
    Phi = E[:2 * n, :2 * n]
    G1 = E[:2 * n, 2 * n:2 * n + k]
    G2 = E[:2 * n, 2 * n + k:]
    G0, G1 = G1 - G2, G2

    nt = int(np.ceil(t_end / h)) + 1
    q = np.zeros((nt, 2 * n))
    acc = np.zeros((nt, n))
    x_init = np.zeros(n) if x0 is None else np.asarray(x0, float).ravel()
    if x0 is None:
        x_init[dofs[0]] = 1e-3
    q[0, :n] = x_init
    xI0 = x_init[dofs]

    def force(j: int) -> np.ndarray:
        jd = j - N
        if jd < 0:
            return ke * xI0
        return me * acc[jd, dofs] + ce * q[jd, n:][dofs] + ke * q[jd, :n][dofs]

    f_prev = force(0)
    acc[0] = Minv @ (-C @ q[0, n:] - K @ q[0, :n] - P @ f_prev)
    for j in range(nt - 1):
        f_next = force(j + 1)
        q[j + 1] = Phi @ q[j] + G0 @ f_prev + G1 @ f_next
        acc[j + 1] = Minv @ (-C @ q[j + 1, n:] - K @ q[j + 1, :n] - P @ f_next)
        f_prev = f_next
    return np.arange(nt) * h, q[:, :n]


def growth_rate(t: np.ndarray, x: np.ndarray, window: float | None = None) -> float:
    """Exponential growth rate of a free response's envelope, 1/s.

    The peak of ``|x|`` (over all columns) in consecutive windows makes an
    envelope; a straight line through its logarithm over the second half of
    the record (after the faster modes have died out) gives the rate σ of
    the dominant characteristic root ``σ ± jω``.

    Parameters
    ----------
    t : ndarray, shape (nt,)
        Times, s (uniform).
    x : ndarray, shape (nt,) or (nt, n)
        Response.
    window : float, optional
        Envelope window, s; should exceed the dominant period. Default: a
        40th of the record.

    Returns
    -------
    float
        σ, 1/s: > 0 growing (unstable), < 0 decaying.
    """
    t = np.asarray(t, float)
    a = np.abs(np.asarray(x, float)).reshape(t.size, -1).max(axis=1)
    win = (t[-1] - t[0]) / 40 if window is None else float(window)
    nw = max(1, int(round(win / (t[1] - t[0]))))
    m = t.size // nw
    if m < 4:
        raise InputError(f"record of {t[-1] - t[0]:.3g} s holds fewer than 4 windows of "
                         f"{win:.3g} s")
    env = a[:m * nw].reshape(m, nw).max(axis=1)
    tc = t[:m * nw].reshape(m, nw).mean(axis=1)
    h = m // 2
    env = np.maximum(env[h:], np.finfo(float).tiny)
    return float(np.polyfit(tc[h:], np.log(env), 1)[0])


# ---------------------------------------------------------------------------
# Monte Carlo
# ---------------------------------------------------------------------------
def normal(mean: float, std: float) -> Callable[[np.random.Generator], float]:
    """Sampler of a normal variable for :func:`monte_carlo`.

    Parameters
    ----------
    mean, std : float
        Mean and standard deviation, in the parameter's unit.

    Returns
    -------
    callable
        ``rng -> float`` drawing from ``N(mean, std²)``.
    """
    return lambda rng: float(rng.normal(mean, std))


def uniform(low: float, high: float) -> Callable[[np.random.Generator], float]:
    """Sampler of a uniform variable for :func:`monte_carlo`.

    Parameters
    ----------
    low, high : float
        Interval [low, high), in the parameter's unit.

    Returns
    -------
    callable
        ``rng -> float``.
    """
    return lambda rng: float(rng.uniform(low, high))


@dataclass
class MonteCarloSummary:
    """Statistics of a sampled critical delay (or any scalar).

    Attributes
    ----------
    mean, std : float
        Mean and standard deviation (ddof = 1) of the finite samples, s.
    p5, p95 : float
        5th and 95th percentiles of all samples (infinite ones included), s.
    n : int
        Number of draws.
    n_infinite : int
        Draws with no critical delay (``inf``).
    samples : ndarray, shape (n,)
        The values, in draw order.
    params : dict of str to ndarray
        The parameter values drawn, by name.
    """

    mean: float
    std: float
    p5: float
    p95: float
    n: int
    n_infinite: int
    samples: np.ndarray = field(repr=False)
    params: dict = field(repr=False)

    def probability_below(self, delay_s: float) -> float:
        """Fraction of draws whose critical delay is at most ``delay_s``.

        Parameters
        ----------
        delay_s : float
            Expected loop delay, s.

        Returns
        -------
        float
            Estimated probability that a loop with that delay is unstable
            (infinite critical delays never count).
        """
        return float(np.mean(self.samples <= delay_s))


def monte_carlo(fn: Callable[..., float], samplers: Mapping[str, object], n: int,
                seed: int | None = 0) -> MonteCarloSummary:
    """Draw parameters, evaluate ``fn`` for each draw, summarise.

    Parameters
    ----------
    fn : callable
        ``fn(**params) -> float`` (or a tuple whose first element is used), e.g.
        a wrapper around :func:`critical_delay_interface` returning τ_cr in s.
    samplers : mapping of str to sampler
        One entry per keyword of ``fn``: a callable ``rng -> value`` (see
        :func:`normal`, :func:`uniform`), an object with an ``rvs`` method
        (a frozen ``scipy.stats`` distribution), or a constant.
    n : int
        Number of draws (≥ 2).
    seed : int or None
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    MonteCarloSummary
    """
    if int(n) != n or n < 2:
        raise InputError(f"n={n}; need an integer >= 2")
    rng = np.random.default_rng(seed)

    def draw(sp):
        if hasattr(sp, "rvs"):
            return float(sp.rvs(random_state=rng))
        if callable(sp):
            return sp(rng)
        return sp

    params = {name: [] for name in samplers}
    vals = np.empty(int(n))
    for i in range(int(n)):
        kw = {name: draw(sp) for name, sp in samplers.items()}
        for name, v in kw.items():
            params[name].append(v)
        r = fn(**kw)
        vals[i] = float(r[0] if isinstance(r, (tuple, list)) else r)
    fin = vals[np.isfinite(vals)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p5, p95 = np.percentile(vals, [5, 95], method="linear")
    return MonteCarloSummary(
        mean=float(fin.mean()) if fin.size else float("inf"),
        std=float(fin.std(ddof=1)) if fin.size > 1 else float("nan"),
        p5=float(p5), p95=float(p95), n=int(n), n_infinite=int(vals.size - fin.size),
        samples=vals, params={k_: np.asarray(v) for k_, v in params.items()})
