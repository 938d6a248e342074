"""The exact response of a whole linear structure: the reference of every hybrid run.

:func:`simulate_linear` integrates ``M ẍ + C ẋ + K x = −M ι ü_g(t) + f(t)``
exactly for inputs that are piecewise linear between their samples
(first-order hold), by the matrix exponential of an augmented matrix. It has
no step-size error: the only approximation is the hold itself.
"""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
import scipy.linalg

from vlab.errors import InputError
from vlab.hybrid.structure import LinearStructure

__all__ = ["simulate_linear", "foh_propagators"]


def foh_propagators(A: np.ndarray, B: np.ndarray, dt: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discretise ż = A z + B u exactly for u piecewise linear between samples.

    z_{k+1} = Φ z_k + Γ₀ u_k + Γ₁ u_{k+1}, from the exponential of the augmented
    matrix [[A, B, 0], [0, 0, I/Δt], [0, 0, 0]]·Δt.

    Parameters
    ----------
    A : ndarray, shape (m, m)
        State matrix (units 1/s).
    B : ndarray, shape (m, p)
        Input matrix.
    dt : float
        Sample interval, s, > 0.

    Returns
    -------
    Phi : ndarray, shape (m, m)
        e^{AΔt}.
    Gamma0 : ndarray, shape (m, p)
        Weight of the sample at the start of the interval.
    Gamma1 : ndarray, shape (m, p)
        Weight of the sample at the end of the interval.
    """
    m, p = B.shape
    aug = np.zeros((m + 2 * p, m + 2 * p))
    aug[:m, :m] = A * dt
    aug[:m, m : m + p] = B * dt
    aug[m : m + p, m + p :] = np.eye(p)
    E = scipy.linalg.expm(aug)
    Phi = E[:m, :m]
    G_hold = E[:m, m : m + p]  # ∫ e^{A(Δt−τ)} B dτ
    G_ramp = E[:m, m + p :]  # ∫ e^{A(Δt−τ)} B τ/Δt dτ
    return Phi, G_hold - G_ramp, G_ramp


def simulate_linear(
    structure: LinearStructure,
    ground_acc,
    dt: float,
    extra_load=None,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact response from rest of a linear structure to a sampled ground acceleration.

    Solves M ẍ + C ẋ + K x = −M ι ü_g(t) + f(t) with ü_g and f linear
    between their samples (first-order hold), exactly at the samples: the
    state-space step uses the matrix exponential, so there is no time-step
    error and no stability limit.

    Parameters
    ----------
    structure : LinearStructure
        The whole structure (M in kg, C in N·s/m, K in N/m, ι).
    ground_acc : array_like, shape (n_steps,)
        Ground acceleration ü_g at t_k = k·dt, m/s², starting at t = 0.
    dt : float
        Sample interval, s, > 0.
    extra_load : array_like, shape (n_steps, n_dof), optional
        Additional external force f on each DOF at the same instants, N
        (e.g. the force of a device not in the model).

    Returns
    -------
    x : ndarray, shape (n_steps, n_dof)
        Displacement relative to the ground, m; x[0] = 0 (at rest).
    v : ndarray, shape (n_steps, n_dof)
        Velocity relative to the ground, m/s.
    abs_acc : ndarray, shape (n_steps, n_dof)
        Absolute acceleration ẍ + ι ü_g, m/s² (= M⁻¹(f − C ẋ − K x)).

    Raises
    ------
    InputError
        For a ground acceleration that is not a finite 1-D array, an
        ``extra_load`` of the wrong shape, or a bad ``dt``.

    Notes
    -----
    Cost: one (2n+2(1+n))² matrix exponential, then one 2n×2n
    matrix–vector product per sample (≈ 1 µs for 10 DOFs); 20 000 samples of
    a 10-DOF model take a few tens of milliseconds.
    """
    if not isinstance(structure, LinearStructure):
        raise InputError(f"structure must be a LinearStructure, found {type(structure).__name__}")
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise InputError(f"dt must be a sample interval in s, found {dt!r}") from None
    if not np.isfinite(dt) or dt <= 0:
        raise InputError(f"dt must be a sample interval > 0 s, found {dt!r}")
    ug = np.asarray(ground_acc, dtype=float)
    if ug.ndim != 1 or ug.size == 0:
        raise InputError(f"ground_acc must be a non-empty 1-D array (m/s²), found shape {ug.shape}")
    if not np.all(np.isfinite(ug)):
        raise InputError("ground_acc (m/s²) contains a NaN or infinite sample")
    n = structure.n_dof
    N = ug.size
    M, C, K = structure.M, structure.C, structure.K
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    # Inputs u = [ü_g, f]: the ground term is −ι ü_g in the acceleration rows.
    if extra_load is None:
        B = np.concatenate([np.zeros(n), -structure.iota])[:, None]
        U = ug[:, None]
        f = None
    else:
        f = np.asarray(extra_load, dtype=float)
        if f.shape != (N, n):
            raise InputError(f"extra_load must have shape ({N}, {n}) (samples × DOFs, N), found {f.shape}")
        if not np.all(np.isfinite(f)):
            raise InputError("extra_load (N) contains a NaN or infinite sample")
        B = np.hstack([np.concatenate([np.zeros(n), -structure.iota])[:, None], np.vstack([np.zeros((n, n)), Minv])])
        U = np.hstack([ug[:, None], f])
    Phi, G0, G1 = foh_propagators(A, B, dt)
    # Forcing of each interval, vectorised; then the recursion z_{k+1} = Φ z_k + q_k.
    Z = np.zeros((N, 2 * n))
    if N > 1:
        Q = U[:-1] @ G0.T + U[1:] @ G1.T
        _recurse(Phi, Q, Z)
    x = Z[:, :n]
    v = Z[:, n:]
    abs_acc = -(x @ (Minv @ K).T + v @ (Minv @ C).T)
    if f is not None:
        abs_acc += f @ Minv.T
    return np.ascontiguousarray(x), np.ascontiguousarray(v), abs_acc


def _recurse(Phi: np.ndarray, Q: np.ndarray, Z: np.ndarray, block: Optional[int] = None) -> None:
    """Fill Z[k+1] = Φ Z[k] + Q[k] from Z[0], k = 0 … len(Q)−1.

    Works in blocks of ``block`` samples: within a block every state is the
    block's initial state propagated by a power of Φ plus a convolution of
    the forcing, both done as matrix products, which keeps the Python loop
    to len(Q)/block iterations (2–3× faster than one product per sample;
    the default block keeps the convolution matrix near 160 × 160).
    """
    m = Phi.shape[0]
    N = Q.shape[0]
    if block is None:
        block = max(4, min(32, 160 // m))
    L = max(1, min(block, N))
    # Powers Φ^1 … Φ^L, stacked: P[j] = Φ^{j+1}.
    P = np.empty((L, m, m))
    P[0] = Phi
    for j in range(1, L):
        P[j] = Phi @ P[j - 1]
    # Within a block starting at state z (index s): Z[s+i+1] = Φ^{i+1} z + Σ_{j≤i} Φ^{i−j} Q[s+j].
    # The convolution as one (L·m) × (L·m) lower block-triangular matrix T.
    T = np.zeros((L * m, L * m))
    eye = np.eye(m)
    for i in range(L):
        for j in range(i + 1):
            T[i * m : (i + 1) * m, j * m : (j + 1) * m] = eye if i == j else P[i - j - 1]
    Pstack = P.reshape(L * m, m)
    s = 0
    while s < N:
        length = min(L, N - s)
        rows = length * m
        forced = T[:rows, :rows] @ Q[s : s + length].reshape(rows)
        Z[s + 1 : s + 1 + length] = (Pstack[:rows] @ Z[s] + forced).reshape(length, m)
        s += length
