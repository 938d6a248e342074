"""Model reduction of a linear structure: static (Guyan) and modal condensation.

Both project the structure on a basis T (x ≈ T x_r) and return the reduced
structure M_r = Tᵀ M T, C_r = Tᵀ C T, K_r = Tᵀ K T with the transformation.
The reduced influence vector is load-consistent: ι_r = M_r⁻¹ Tᵀ M ι, so that
the reduced earthquake load −M_r ι_r ü_g equals the projected load
−Tᵀ M ι ü_g. To recover physical responses map back with x = T x_r; absolute
accelerations are then T ẍ_r + ι ü_g with the full structure's ι.
"""

from __future__ import annotations

from typing import Sequence, Tuple, Union

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.structure import LinearStructure, modal_analysis

__all__ = ["guyan", "modal_reduction"]


def _project(structure: LinearStructure, T: np.ndarray, names) -> LinearStructure:
    M = T.T @ structure.M @ T
    C = T.T @ structure.C @ T
    K = T.T @ structure.K @ T
    # Symmetrise the round-off of the triple products.
    M, C, K = (0.5 * (A + A.T) for A in (M, C, K))
    iota = np.linalg.solve(M, T.T @ structure.M @ structure.iota)
    return LinearStructure(M, C, K, iota, names)


def guyan(structure: LinearStructure, master_dofs: Sequence[Union[int, str]]) -> Tuple[LinearStructure, np.ndarray]:
    """Static (Guyan) condensation onto master DOFs.

    The slave DOFs follow the masters statically (no load on the slaves):
    x_s = −K_ss⁻¹ K_sm x_m, so with the DOFs ordered [masters; slaves]
    T = [I; −K_ss⁻¹ K_sm]. Exact for static loads on the masters; a
    Rayleigh–Ritz approximation in dynamics, so every reduced natural
    frequency is at or above the exact one, accurate while the frequencies
    of interest stay well below those of the structure with the masters
    fixed.

    Parameters
    ----------
    structure : LinearStructure
        The full structure (kg, N·s/m, N/m).
    master_dofs : sequence of int or str
        The DOFs to keep, by index or name, in the order wanted in the
        reduced model.

    Returns
    -------
    reduced : LinearStructure
        Tᵀ M T (kg), Tᵀ C T (N·s/m), Tᵀ K T (N/m) on the masters, with the
        masters' names and the load-consistent ι_r = M_r⁻¹ Tᵀ M ι.
    T : ndarray, shape (n_dof, n_masters)
        Transformation in the original DOF order: x = T x_m (dimensionless;
        the rows of the masters are the identity).

    Raises
    ------
    InputError
        For an empty, repeated or unknown master DOF.
    """
    if not isinstance(structure, LinearStructure):
        raise InputError(f"structure must be a LinearStructure, found {type(structure).__name__}")
    m_idx = structure.dof_indices(master_dofs)
    s_idx = np.array([i for i in range(structure.n_dof) if i not in set(m_idx.tolist())], dtype=int)
    n = structure.n_dof
    T = np.zeros((n, m_idx.size))
    T[m_idx, np.arange(m_idx.size)] = 1.0
    if s_idx.size:
        K = structure.K
        Kss = K[np.ix_(s_idx, s_idx)]
        Ksm = K[np.ix_(s_idx, m_idx)]
        T[s_idx, :] = -np.linalg.solve(Kss, Ksm)
    reduced = _project(structure, T, tuple(structure.dof_names[i] for i in m_idx))
    return reduced, T


def modal_reduction(structure: LinearStructure, n_modes: int) -> Tuple[LinearStructure, np.ndarray]:
    """Reduction to the first undamped modes (modal coordinates).

    T = Φ_k, the first ``n_modes`` mass-normalised mode shapes, so that
    M_r = I, K_r = diag(ω_j²) and C_r = Φ_kᵀ C Φ_k (diagonal, 2ζ_jω_j, for
    classical damping; full otherwise). The kept natural frequencies are
    exactly those of the full structure.

    Parameters
    ----------
    structure : LinearStructure
        The full structure (kg, N·s/m, N/m).
    n_modes : int
        Number of modes to keep, 1 ≤ n_modes ≤ n_dof, lowest first.

    Returns
    -------
    reduced : LinearStructure
        The structure in modal coordinates q (units √kg·m): M_r = I,
        C_r (1/s), K_r (1/s²), ι_r = Φ_kᵀ M ι (the participation factors),
        DOF names ``mode1`` … ``modeK``.
    T : ndarray, shape (n_dof, n_modes)
        The mode shapes Φ_k (1/√kg): x = Φ_k q.

    Raises
    ------
    InputError
        For a number of modes outside 1 … n_dof.
    """
    if not isinstance(structure, LinearStructure):
        raise InputError(f"structure must be a LinearStructure, found {type(structure).__name__}")
    n = structure.n_dof
    if isinstance(n_modes, (bool, np.bool_)) or not isinstance(n_modes, (int, np.integer)) or not 1 <= n_modes <= n:
        raise InputError(f"n_modes must be an integer from 1 to {n} (the number of DOFs), found {n_modes!r}")
    _, phi = modal_analysis(structure.M, structure.K)
    T = phi[:, : int(n_modes)].copy()
    reduced = _project(structure, T, tuple(f"mode{j + 1}" for j in range(int(n_modes))))
    return reduced, T
