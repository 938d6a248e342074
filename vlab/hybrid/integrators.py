"""Explicit time integrators for the computational substructure of an RTHS loop.

Every integrator advances ``M ẍ + C ẋ + K x = P(t)`` (SI: kg, N·s/m, N/m, N)
with the same two calls per loop step::

    x_target = integ.predict()   # displacement at t_{n+1}, from the committed state n only
    ...                          # the loading system imposes it, the forces are measured
    integ.commit(load)           # load P_{n+1} (N) on every DOF: finishes step n+1

``predict`` is explicit: it needs no load at ``t_{n+1}``, so the displacement
can be sent to the actuators before the restoring force of the physical
specimen is measured. The caller builds the load, typically
``−M ι ü_g(t_{n+1}) + interface forces``.

Methods (equations in METHODS.md, "Time integration"):

- :class:`CentralDifference` — explicit Newmark (γ = ½, β = 0); stable for
  Δt ≤ 2/ω_max.
- :class:`ChenRicles` — the CR algorithm (Chen & Ricles 2008); unconditionally
  stable for linear systems, the accuracy of average-acceleration Newmark.
- :class:`KRAlpha` — KR-α (Kolay & Ricles 2014), CR with controllable
  high-frequency dissipation ρ∞.
- :class:`ExactStateSpace` — the state-space solution over the step with the
  load held (zero-order hold) or linearly extrapolated, by matrix exponential.
- :class:`RK4` — classical Runge–Kutta on the state space with the load held
  over the step.

Implementation: each method is linear, so its two half-steps are precomputed
once as matrices acting on a stacked state vector; :meth:`Integrator.predict`
is one matrix–vector product and :meth:`Integrator.commit` one product plus
two copies, into preallocated arrays.
"""

from __future__ import annotations

import inspect
from typing import Dict, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg

from vlab.errors import InputError
from vlab.jit import matvec, njit

__all__ = [
    "Integrator",
    "CentralDifference",
    "ChenRicles",
    "KRAlpha",
    "ExactStateSpace",
    "RK4",
    "INTEGRATORS",
    "make_integrator",
    "integrator_predict",
    "integrator_commit",
]


@njit
def integrator_predict(integ) -> None:
    """:meth:`Integrator.predict` in compiled code: fill the prediction (x₁, v₁) from the state.

    Parameters
    ----------
    integ : tuple
        :attr:`Integrator.kernel`; its prediction block ``[x₁ | v₁]`` is filled.
    """
    Gp, _Gc, _e, s, pred, _load, _snew = integ
    matvec(Gp, s, pred)


@njit
def integrator_commit(integ, load) -> None:
    """:meth:`Integrator.commit` in compiled code, after :func:`integrator_predict`.

    Parameters
    ----------
    integ : tuple
        :attr:`Integrator.kernel`; its state is advanced.
    load : ndarray
        The load P_{n+1} on every DOF, N.
    """
    _Gp, Gc, e, s, _pred, held, snew = integ
    held[:] = load
    matvec(Gc, e, snew)
    s[:] = snew


class _Lin:
    """A linear expression Σ_j A_j s_j in named vector symbols s_j (build-time only).

    Lets each method's update be written as its equations, e.g.
    ``a1 = Minv @ (P - C @ v1 - K @ x1)``, and then turned into matrices.
    """

    __array_ufunc__ = None  # make ndarray @ _Lin defer to _Lin.__rmatmul__

    def __init__(self, terms: Dict[str, np.ndarray]):
        self.terms = terms

    @staticmethod
    def symbol(name: str, n: int) -> "_Lin":
        return _Lin({name: np.eye(n)})

    def __add__(self, other: "_Lin") -> "_Lin":
        out = dict(self.terms)
        for k, v in other.terms.items():
            out[k] = out[k] + v if k in out else v
        return _Lin(out)

    def __neg__(self) -> "_Lin":
        return _Lin({k: -v for k, v in self.terms.items()})

    def __sub__(self, other: "_Lin") -> "_Lin":
        return self + (-other)

    def __mul__(self, c: float) -> "_Lin":
        return _Lin({k: float(c) * v for k, v in self.terms.items()})

    __rmul__ = __mul__

    def __rmatmul__(self, A: np.ndarray) -> "_Lin":
        return _Lin({k: np.asarray(A, dtype=float) @ v for k, v in self.terms.items()})

    def matrix(self, layout: Sequence[Tuple[str, int]], n_rows: int) -> np.ndarray:
        blocks = []
        for name, size in layout:
            blocks.append(self.terms.get(name, np.zeros((n_rows, size))))
        unknown = set(self.terms) - {name for name, _ in layout}
        if unknown:  # pragma: no cover - a programming error in a subclass
            raise RuntimeError(f"expression uses symbols outside the layout: {sorted(unknown)}")
        return np.hstack(blocks)


def _square(name: str, value, unit: str, n: Optional[int]) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a square matrix of numbers ({unit}), found {value!r}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or (n is not None and arr.shape[0] != n):
        expected = "(n, n)" if n is None else f"({n}, {n})"
        raise InputError(f"{name} ({unit}): expected a square matrix of shape {expected}, found shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} ({unit}) contains a NaN or infinite entry")
    return arr


def _omega_max(M: np.ndarray, K: np.ndarray) -> float:
    """Largest undamped circular frequency √max eig(M⁻¹K), rad/s (0 when K ≤ 0)."""
    lam = scipy.linalg.eigvals(K, M)
    lam = lam[np.isfinite(lam)].real
    return float(np.sqrt(max(float(np.max(lam)), 0.0))) if lam.size else 0.0


def is_matrix_integrator(integrator) -> bool:
    """True when ``integrator`` is an :class:`Integrator` whose predict/commit are the matrix ones.

    The partitions' compiled kernels repeat exactly those (``integrator_predict``,
    ``integrator_commit``); a subclass that overrides them runs the plain steps.
    """
    cls = type(integrator)
    return (isinstance(integrator, Integrator) and cls.predict is Integrator.predict
            and cls.commit is Integrator.commit)


class Integrator:
    """Base class of the explicit RTHS integrators: ``predict()`` then ``commit(load)``.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg (invertible).
    C : array_like, shape (n, n)
        Damping matrix, N·s/m.
    K : array_like, shape (n, n)
        Stiffness matrix, N/m (the restoring force of the computational part
        is K x; forces of a physical specimen come in through the load).
    dt : float
        Time step, s, > 0.

    Attributes
    ----------
    M, C, K : ndarray, shape (n, n)
        The matrices as given (kg, N·s/m, N/m); changing them later has no
        effect (the step matrices are built once).
    x, v, a : ndarray, shape (n,)
        Committed displacement (m), velocity (m/s) and acceleration (m/s²)
        at step n: views of a preallocated array, updated in place by
        :meth:`commit` (copy them to keep a value).
    x_pred, v_pred : ndarray, shape (n,)
        Displacement (m) and velocity estimate (m/s) at step n+1 from the
        last :meth:`predict`; views, updated in place.
    dt : float
        Time step, s.
    n_dof : int
        Number of DOFs.

    Notes
    -----
    A subclass declares ``name``, the extra state it keeps (``_extra``) and
    writes its update as equations in :meth:`_predict_map` and
    :meth:`_commit_map`; the base class turns them into matrices once. The
    state vector is s = [x, v, a, extra…]; predict computes [x₁, v₁] = G_p s
    and commit computes s' = G_c [s, x₁, v₁, P].
    """

    #: Registry name (the ``make_integrator`` key).
    name: str = ""
    #: Extra state vectors (each n long) kept after x, v, a.
    _extra: Tuple[str, ...] = ()

    def __init__(self, M, C, K, dt: float):
        M = _square("M", M, "kg", None)
        n = M.shape[0]
        if n == 0:
            raise InputError("M must have at least one DOF, found shape (0, 0)")
        self.M = M
        self.C = _square("C", C, "N·s/m", n)
        self.K = _square("K", K, "N/m", n)
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise InputError(f"dt must be a time step in s, found {dt!r}") from None
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f"dt must be a time step > 0 s, found {dt!r}")
        self.dt = dt
        self.n_dof = n
        try:
            self._Minv = np.linalg.inv(M)
        except np.linalg.LinAlgError:
            raise InputError("M is singular: every DOF of the computational substructure needs mass") from None
        if not np.all(np.isfinite(self._Minv)) or np.linalg.cond(M) > 1e14:
            raise InputError(f"M is singular or nearly so (condition number {np.linalg.cond(M):.3g})")
        self._check_step()
        self._build()
        self.reset()

    # --- construction --------------------------------------------------------------------
    def _check_step(self) -> None:
        """Raise InputError when ``dt`` is outside the method's stability range."""

    def _predict_map(self, s: Dict[str, _Lin]) -> Tuple[_Lin, _Lin]:
        """Return (x₁, v₁) as expressions in the state symbols (x, v, a, extra)."""
        raise NotImplementedError

    def _commit_map(self, s: Dict[str, _Lin]) -> Dict[str, _Lin]:
        """Return the new state {x, v, a, extra…} in the symbols of the state, x1, v1, P."""
        raise NotImplementedError

    def _build(self) -> None:
        n = self.n_dof
        names = ("x", "v", "a") + tuple(self._extra)
        m = n * len(names)
        self._m = m
        state_layout = [(k, n) for k in names]
        full_layout = state_layout + [("x1", n), ("v1", n), ("P", n)]
        sym = {k: _Lin.symbol(k, n) for k, _ in full_layout}
        x1, v1 = self._predict_map({k: sym[k] for k in names})
        self._Gp = np.ascontiguousarray(np.vstack([x1.matrix(state_layout, n), v1.matrix(state_layout, n)]))
        new = self._commit_map(sym)
        self._Gc = np.ascontiguousarray(np.vstack([new[k].matrix(full_layout, n) for k in names]))
        # One buffer: [state (m) | x1, v1 (2n) | P (n)], views into it.
        self._e = np.zeros(m + 3 * n)
        self._s = self._e[:m]
        self._pred = self._e[m : m + 2 * n]
        self._load = self._e[m + 2 * n :]
        self._snew = np.zeros(m)
        self.x = self._e[0:n]
        self.v = self._e[n : 2 * n]
        self.a = self._e[2 * n : 3 * n]
        self.x_pred = self._pred[:n]
        self.v_pred = self._pred[n:]
        self._extra_views = {k: self._e[(3 + i) * n : (4 + i) * n] for i, k in enumerate(self._extra)}
        self._predicted = False
        #: what :func:`integrator_predict` and :func:`integrator_commit` take
        self.kernel = (self._Gp, self._Gc, self._e, self._s, self._pred, self._load, self._snew)

    # --- the loop ------------------------------------------------------------------------
    def reset(self, x0=None, v0=None, load0=None) -> None:
        """Set the committed state at t = 0; the acceleration follows from equilibrium.

        Parameters
        ----------
        x0 : array_like, shape (n,), optional
            Initial displacement, m; zeros by default.
        v0 : array_like, shape (n,), optional
            Initial velocity, m/s; zeros by default.
        load0 : array_like, shape (n,), optional
            Load at t = 0, N; zeros by default. The initial acceleration is
            a₀ = M⁻¹(load0 − C v0 − K x0), and load0 is the load assumed held
            before the first commit.

        Raises
        ------
        InputError
            For a vector of the wrong length.
        """
        n = self.n_dof
        self._e[:] = 0.0
        for name, val, view in (("x0", x0, self.x), ("v0", v0, self.v), ("load0", load0, self._load)):
            if val is not None:
                arr = np.asarray(val, dtype=float).reshape(-1)
                if arr.shape != (n,):
                    raise InputError(f"{name} must have {n} entries (one per DOF), found shape {np.shape(val)}")
                view[:] = arr
        self.a[:] = self._Minv @ (self._load - self.C @ self.v - self.K @ self.x)
        self._init_extra()
        self._predicted = False

    def _init_extra(self) -> None:
        """Initialise the extra state after reset (the load vector holds load0)."""
        for view in self._extra_views.values():
            view[:] = self._load

    def predict(self) -> np.ndarray:
        """Displacement at step n+1 from the committed state n (explicit).

        Also updates :attr:`v_pred`, the velocity estimate at n+1 (m/s): exact
        for the methods whose velocity update is explicit (CR, KR-α, exact,
        RK4), v_n + Δt a_n for central difference. Calling it again before
        :meth:`commit` returns the same values.

        Returns
        -------
        ndarray, shape (n,)
            x_{n+1}, m: a view of the integrator's buffer (:attr:`x_pred`),
            overwritten by the next call; copy it to keep it.
        """
        np.dot(self._Gp, self._s, out=self._pred)
        self._predicted = True
        return self.x_pred

    def commit(self, load) -> None:
        """Finish step n+1 with the load P_{n+1}: update x, v, a.

        Parameters
        ----------
        load : array_like, shape (n,)
            External load at t_{n+1} on every DOF, N (e.g.
            −M ι ü_g(t_{n+1}) plus the interface forces measured on the
            physical substructure). Calls :meth:`predict` first if it was not
            called since the last commit.

        Raises
        ------
        InputError
            When ``load`` does not have one entry per DOF.
        """
        if np.shape(load) != self._load.shape:
            raise InputError(f"load must have {self.n_dof} entries (N, one per DOF), found shape {np.shape(load)}")
        if not self._predicted:
            np.dot(self._Gp, self._s, out=self._pred)
        self._load[:] = load
        np.dot(self._Gc, self._e, out=self._snew)
        self._s[:] = self._snew
        self._predicted = False

    # --- analysis ------------------------------------------------------------------------
    @property
    def state_names(self) -> Tuple[str, ...]:
        """Names of the state blocks, each ``n_dof`` long: ``("x", "v", "a", …)``."""
        return ("x", "v", "a") + tuple(self._extra)

    def transition(self) -> Tuple[np.ndarray, np.ndarray]:
        """The step as a linear map: s_{n+1} = A s_n + B P_{n+1}.

        The state s stacks the blocks of :attr:`state_names` (x in m, v in
        m/s, a in m/s², loads in N). The eigenvalues of A give the spectral
        radius and the period elongation of the method.

        Returns
        -------
        A : ndarray, shape (m, m)
            Amplification matrix.
        B : ndarray, shape (m, n)
            Load matrix.
        """
        m, n = self._m, self.n_dof
        Gs, Gpred, GP = self._Gc[:, :m], self._Gc[:, m : m + 2 * n], self._Gc[:, m + 2 * n :]
        return Gs + Gpred @ self._Gp, GP.copy()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_dof={self.n_dof}, dt={self.dt!r})"


class CentralDifference(Integrator):
    """Explicit Newmark (γ = ½, β = 0), the central-difference method.

    x_{n+1} = x_n + Δt v_n + (Δt²/2) a_n;
    (M + ½Δt C) a_{n+1} = P_{n+1} − K x_{n+1} − C (v_n + ½Δt a_n);
    v_{n+1} = v_n + (Δt/2)(a_n + a_{n+1}).

    Conditionally stable: Δt ≤ 2/ω_max (ω_max the largest undamped circular
    frequency of M, K), whatever the damping. Second-order accurate; the
    period shrinks: cos(ω̄Δt) = 1 − (ωΔt)²/2.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.

    Raises
    ------
    InputError
        When Δt > 2/ω_max.
    """

    name = "central-difference"

    def _check_step(self) -> None:
        w = _omega_max(self.M, self.K)
        if w * self.dt > 2.0:
            raise InputError(
                f"central-difference is unstable at dt = {self.dt:.6g} s: the highest natural frequency "
                f"ω_max = {w:.6g} rad/s ({w / (2 * np.pi):.6g} Hz) needs dt ≤ 2/ω_max = {2.0 / w:.6g} s "
                f"(ω_max·dt = {w * self.dt:.4g} > 2); use a smaller step or 'cr', 'kr-alpha', 'exact'"
            )

    def _predict_map(self, s):
        dt, x, v, a = self.dt, s["x"], s["v"], s["a"]
        return x + dt * v + (0.5 * dt * dt) * a, v + dt * a

    def _commit_map(self, s):
        dt, v, a, x1, P = self.dt, s["v"], s["a"], s["x1"], s["P"]
        Dinv = np.linalg.inv(self.M + 0.5 * dt * self.C)
        a1 = Dinv @ (P - self.K @ x1 - self.C @ (v + (0.5 * dt) * a))
        v1 = v + (0.5 * dt) * (a + a1)
        return {"x": x1, "v": v1, "a": a1}


class ChenRicles(Integrator):
    """The CR algorithm (Chen & Ricles 2008): explicit, unconditionally stable (linear).

    α₁ = α₂ = (4M + 2Δt C + Δt² K)⁻¹ 4M;
    v_{n+1} = v_n + Δt α₁ a_n; x_{n+1} = x_n + Δt v_n + Δt² α₂ a_n;
    M a_{n+1} = P_{n+1} − C v_{n+1} − K x_{n+1}.

    For a linear system it has the stability and accuracy of the
    average-acceleration (trapezoidal) Newmark method: no numerical damping,
    period elongation tan(ω̄Δt/2) = ωΔt/2. Both x_{n+1} and v_{n+1} are known
    at predict.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.
    """

    name = "cr"

    def _predict_map(self, s):
        dt, x, v, a = self.dt, s["x"], s["v"], s["a"]
        alpha = np.linalg.solve(4 * self.M + 2 * dt * self.C + dt * dt * self.K, 4 * self.M)
        return x + dt * v + (dt * dt) * (alpha @ a), v + dt * (alpha @ a)

    def _commit_map(self, s):
        x1, v1, P = s["x1"], s["v1"], s["P"]
        a1 = self._Minv @ (P - self.C @ v1 - self.K @ x1)
        return {"x": x1, "v": v1, "a": a1}


class KRAlpha(Integrator):
    """KR-α (Kolay & Ricles 2014): explicit, unconditionally stable, dissipation ρ∞.

    With the generalised-α parameters (convention x_{n+1−α} = (1−α) x_{n+1}
    + α x_n)::

        α_f = ρ∞/(1+ρ∞), α_m = (2ρ∞−1)/(1+ρ∞),
        γ = ½ − α_m + α_f, β = ¼(1 − α_m + α_f)²,
        D = M + γΔt C + βΔt² K, α₁ = D⁻¹M, α₂ = (½ + γ) α₁,
        α₃ = D⁻¹(α_m M + α_f γΔt C + α_f βΔt² K);
        v_{n+1} = v_n + Δt α₁ a_n; x_{n+1} = x_n + Δt v_n + Δt² α₂ a_n;
        M[(I − α₃) a_{n+1} + α₃ a_n] = P_{n+1−α_f} − C v_{n+1−α_f} − K x_{n+1−α_f}.

    (OpenSees's KRAlphaExplicit stores α_F = 1 − α_f = 1/(1+ρ∞) and
    α_M = 1 − α_m = (2−ρ∞)/(1+ρ∞): the weights of the new step.) ρ∞ = 1
    is the CR algorithm; ρ∞ < 1 damps the high frequencies, the spectral
    radius tending to ρ∞ as ωΔt → ∞. Second-order accurate.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.
    rho_inf : float, default 0.5
        Spectral radius at infinite frequency, dimensionless, 0 ≤ ρ∞ ≤ 1.

    Raises
    ------
    InputError
        When ρ∞ is outside [0, 1].
    """

    name = "kr-alpha"
    _extra = ("p0",)  # the load of the committed step n, for P_{n+1−α_f}

    def __init__(self, M, C, K, dt: float, rho_inf: float = 0.5):
        try:
            rho = float(rho_inf)
        except (TypeError, ValueError):
            raise InputError(f"rho_inf must be a number in [0, 1], found {rho_inf!r}") from None
        if not (0.0 <= rho <= 1.0):
            raise InputError(f"rho_inf must be in [0, 1] (spectral radius at infinite frequency), found {rho_inf!r}")
        self.rho_inf = rho
        self.alpha_f = rho / (1.0 + rho)
        self.alpha_m = (2.0 * rho - 1.0) / (1.0 + rho)
        self.gamma = 0.5 - self.alpha_m + self.alpha_f
        self.beta = 0.25 * (1.0 - self.alpha_m + self.alpha_f) ** 2
        super().__init__(M, C, K, dt)

    def _alphas(self):
        dt, M, C, K = self.dt, self.M, self.C, self.K
        D = M + self.gamma * dt * C + self.beta * dt * dt * K
        a1 = np.linalg.solve(D, M)
        a3 = np.linalg.solve(D, self.alpha_m * M + self.alpha_f * self.gamma * dt * C
                             + self.alpha_f * self.beta * dt * dt * K)
        return a1, (0.5 + self.gamma) * a1, a3

    def _predict_map(self, s):
        dt, x, v, a = self.dt, s["x"], s["v"], s["a"]
        a1, a2, _ = self._alphas()
        return x + dt * v + (dt * dt) * (a2 @ a), v + dt * (a1 @ a)

    def _commit_map(self, s):
        x, v, a, p0, x1, v1, P = (s[k] for k in ("x", "v", "a", "p0", "x1", "v1", "P"))
        _, _, a3 = self._alphas()
        af = self.alpha_f
        n = self.n_dof
        Meff_inv = np.linalg.inv(self.M @ (np.eye(n) - a3))
        g1 = P - self.C @ v1 - self.K @ x1  # unbalanced force at n+1 (without inertia)
        g0 = p0 - self.C @ v - self.K @ x  # and at n
        acc = Meff_inv @ ((1.0 - af) * g1 + af * g0 - (self.M @ a3) @ a)
        return {"x": x1, "v": v1, "a": acc, "p0": P}

    def __repr__(self) -> str:
        return f"KRAlpha(n_dof={self.n_dof}, dt={self.dt!r}, rho_inf={self.rho_inf!r})"


def _state_matrices(M, C, K, Minv):
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, n)), Minv])
    return A, B


class ExactStateSpace(Integrator):
    """The exact solution over each step for a load held or extrapolated, by matrix exponential.

    With z = [x, v], ż = A z + B P: z_{n+1} = e^{AΔt} z_n + ∫₀^Δt e^{A(Δt−τ)} B P(t_n + τ) dτ,
    the load over the step being known at t_n (explicit):

    - ``hold="zero"`` (zero-order hold): P = P_n, the load committed at n.
      Exact when the load is constant over each step; for a smooth load
      this lags it by Δt/2 on average (first-order accurate).
    - ``hold="linear"``: P = P_n + (τ/Δt)(P_n − P_{n−1}), extrapolated from
      the last two committed loads: second-order accurate for a smooth load,
      but it amplifies load noise.

    Unconditionally stable for a stable structure; no period error.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.
    hold : {"zero", "linear"}, default "zero"
        How the load is carried over the step (above).

    Raises
    ------
    InputError
        For an unknown ``hold``.
    """

    name = "exact"
    _extra = ("p0",)  # the load committed at n (and at n−1, "pm1", for hold="linear")

    def __init__(self, M, C, K, dt: float, hold: str = "zero"):
        if hold not in ("zero", "linear"):
            raise InputError(f"hold must be 'zero' (zero-order hold) or 'linear' (extrapolation), found {hold!r}")
        self.hold = hold
        self._extra = ("p0",) if hold == "zero" else ("p0", "pm1")
        super().__init__(M, C, K, dt)

    def _propagators(self):
        n = self.n_dof
        A, B = _state_matrices(self.M, self.C, self.K, self._Minv)
        aug = np.zeros((4 * n, 4 * n))
        aug[: 2 * n, : 2 * n] = A * self.dt
        aug[: 2 * n, 2 * n : 3 * n] = B * self.dt
        aug[2 * n : 3 * n, 3 * n :] = np.eye(n)
        E = scipy.linalg.expm(aug)
        # E[:2n,:2n] = e^{AΔt}; E[:2n,2n:3n] = ∫ e^{A(Δt−τ)} B dτ; E[:2n,3n:] = ∫ e^{A(Δt−τ)} B τ/Δt dτ
        return E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n : 3 * n], E[: 2 * n, 3 * n :]

    def _predict_map(self, s):
        n = self.n_dof
        Phi, G0, G1 = self._propagators()
        x, v, p0 = s["x"], s["v"], s["p0"]
        if self.hold == "zero":
            z1x = Phi[:n, :n] @ x + Phi[:n, n:] @ v + G0[:n] @ p0
            z1v = Phi[n:, :n] @ x + Phi[n:, n:] @ v + G0[n:] @ p0
        else:
            dp = p0 - s["pm1"]
            z1x = Phi[:n, :n] @ x + Phi[:n, n:] @ v + G0[:n] @ p0 + G1[:n] @ dp
            z1v = Phi[n:, :n] @ x + Phi[n:, n:] @ v + G0[n:] @ p0 + G1[n:] @ dp
        return z1x, z1v

    def _commit_map(self, s):
        x1, v1, P, p0 = s["x1"], s["v1"], s["P"], s["p0"]
        a1 = self._Minv @ (P - self.C @ v1 - self.K @ x1)
        new = {"x": x1, "v": v1, "a": a1, "p0": P}
        if self.hold == "linear":
            new["pm1"] = p0
        return new

    def __repr__(self) -> str:
        return f"ExactStateSpace(n_dof={self.n_dof}, dt={self.dt!r}, hold={self.hold!r})"


class RK4(Integrator):
    """Classical fourth-order Runge–Kutta on the state space, load held over the step.

    z = [x, v], ż = A z + B P_n on [t_n, t_{n+1}] (the load committed at n).
    For this linear system the four stages collapse exactly to
    z_{n+1} = T z_n + Δt S B P_n with h = Δt,
    T = I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24 and
    S = I + hA/2 + (hA)²/6 + (hA)³/24, which is what is computed.
    Fourth-order for free vibration; first-order in a smooth load (the hold
    lags it by Δt/2). Stable for an undamped mode when ωΔt ≤ 2√2.

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.

    Raises
    ------
    InputError
        When the step makes the scheme unstable (spectral radius of T above
        1 for a model whose exact solution is stable).
    """

    name = "rk4"
    _extra = ("p0",)

    def _matrices(self):
        A, B = _state_matrices(self.M, self.C, self.K, self._Minv)
        hA = A * self.dt
        I = np.eye(A.shape[0])
        hA2 = hA @ hA
        hA3 = hA2 @ hA
        T = I + hA + hA2 / 2.0 + hA3 / 6.0 + hA3 @ hA / 24.0
        S = I + hA / 2.0 + hA2 / 6.0 + hA3 / 24.0
        return A, T, self.dt * S @ B

    def _check_step(self) -> None:
        A, T, _ = self._matrices()
        rho = float(np.max(np.abs(np.linalg.eigvals(T))))
        rho_exact = float(np.max(np.abs(np.linalg.eigvals(scipy.linalg.expm(A * self.dt)))))
        if rho > max(1.0, rho_exact) + 1e-12:
            w = _omega_max(self.M, self.K)
            limit = 2.0 * np.sqrt(2.0) / w if w > 0 else np.inf
            raise InputError(
                f"rk4 is unstable at dt = {self.dt:.6g} s: spectral radius {rho:.6g} > 1 "
                f"(ω_max = {w:.6g} rad/s, ω_max·dt = {w * self.dt:.4g}; for undamped modes RK4 needs "
                f"ω_max·dt ≤ 2√2, dt ≤ {limit:.6g} s); use a smaller step or 'exact'"
            )

    def _predict_map(self, s):
        n = self.n_dof
        _, T, G = self._matrices()
        x, v, p0 = s["x"], s["v"], s["p0"]
        return (T[:n, :n] @ x + T[:n, n:] @ v + G[:n] @ p0,
                T[n:, :n] @ x + T[n:, n:] @ v + G[n:] @ p0)

    def _commit_map(self, s):
        x1, v1, P = s["x1"], s["v1"], s["P"]
        a1 = self._Minv @ (P - self.C @ v1 - self.K @ x1)
        return {"x": x1, "v": v1, "a": a1, "p0": P}


#: The integrators by their ``make_integrator`` name.
INTEGRATORS: Dict[str, type] = {
    "central-difference": CentralDifference,
    "cr": ChenRicles,
    "kr-alpha": KRAlpha,
    "exact": ExactStateSpace,
    "rk4": RK4,
}


def make_integrator(name: str, M, C, K, dt: float, **opts) -> Integrator:
    """Build an integrator by its registry name.

    Parameters
    ----------
    name : str
        One of the keys of :data:`INTEGRATORS`: ``"central-difference"``,
        ``"cr"``, ``"kr-alpha"``, ``"exact"``, ``"rk4"``.
    M, C, K : array_like, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m).
    dt : float
        Time step, s.
    **opts
        Options of the method: ``rho_inf`` (kr-alpha, dimensionless),
        ``hold`` (exact, "zero" or "linear").

    Returns
    -------
    Integrator
        The integrator, reset to rest.

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones), an option the
        method does not take, or a step outside its stability range.
    """
    try:
        cls = INTEGRATORS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown integrator {name!r}: expected one of {', '.join(INTEGRATORS)}") from None
    params = inspect.signature(cls.__init__).parameters
    accepted = [p for p in params if p not in ("self", "M", "C", "K", "dt")]
    unknown = sorted(set(opts) - set(accepted))
    if unknown:
        allowed = ", ".join(accepted) if accepted else "none"
        raise InputError(f"integrator {name!r} takes no option {', '.join(map(repr, unknown))} (options: {allowed})")
    return cls(M, C, K, dt, **opts)
