"""Linear structural models of the computational substructure.

A :class:`LinearStructure` holds the mass, damping and stiffness matrices of a
linear structure in SI units (kg, N·s/m, N/m) together with the ground-motion
influence vector ``iota`` and one name per degree of freedom (DOF). Its
equation of motion, with ``x`` the displacements relative to the ground, is

    M ẍ + C ẋ + K x = −M ι ü_g(t) + f(t).

Builders make the common models (:func:`shear_building`) and damping matrices
(:func:`rayleigh_damping`, :func:`stiffness_proportional_damping`,
:func:`modal_damping`); :func:`modal_analysis` and :func:`damped_modes` give
the undamped and the damped modal properties.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np
import scipy.linalg

from vlab.errors import InputError

__all__ = [
    "LinearStructure",
    "shear_building",
    "rayleigh_damping",
    "stiffness_proportional_damping",
    "modal_damping",
    "modal_analysis",
    "damped_modes",
]

#: Relative asymmetry |A − Aᵀ| / max|A| accepted as round-off.
_SYMMETRY_RTOL = 1e-9

DofSelector = Union[int, str]


def _as_matrix(name: str, value, unit: str, n: Optional[int] = None) -> np.ndarray:
    """Return ``value`` as a finite square float matrix, or raise InputError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a square matrix of numbers ({unit}), found {value!r}") from None
    if arr.ndim == 0 and n in (None, 1):
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        expected = f"({n}, {n})" if n is not None else "(n, n)"
        raise InputError(f"{name} must be a square matrix ({unit}): expected shape {expected}, found {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise InputError(f"{name} ({unit}): expected shape ({n}, {n}) like M, found {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} ({unit}) contains a NaN or infinite entry")
    return arr


def _check_symmetric(name: str, arr: np.ndarray, unit: str) -> None:
    scale = float(np.max(np.abs(arr))) if arr.size else 0.0
    asym = np.abs(arr - arr.T)
    worst = float(np.max(asym)) if arr.size else 0.0
    if worst > _SYMMETRY_RTOL * max(scale, np.finfo(float).tiny):
        i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise InputError(
            f"{name} must be symmetric: {name}[{i},{j}] = {arr[i, j]:.6g} {unit} but "
            f"{name}[{j},{i}] = {arr[j, i]:.6g} {unit} (allowed relative asymmetry {_SYMMETRY_RTOL:g})"
        )


def _check_positive_definite(name: str, arr: np.ndarray, unit: str) -> None:
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        lam = np.linalg.eigvalsh(0.5 * (arr + arr.T))
        raise InputError(
            f"{name} must be positive definite: its smallest eigenvalue is {lam[0]:.6g} {unit} "
            f"(largest {lam[-1]:.6g} {unit})"
        ) from None


def _check_positive_semidefinite(name: str, arr: np.ndarray, unit: str) -> None:
    lam = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if lam.size and lam[0] < -1e-9 * max(abs(lam[-1]), np.finfo(float).tiny):
        raise InputError(
            f"{name} must be positive semi-definite (no negative damping): its smallest "
            f"eigenvalue is {lam[0]:.6g} {unit} (largest {lam[-1]:.6g} {unit})"
        )


@dataclass(frozen=True, eq=False)
class LinearStructure:
    """A linear structure: mass, damping and stiffness matrices, SI units.

    The equation of motion, ``x`` relative to the ground, is
    ``M ẍ + C ẋ + K x = −M ι ü_g + f``. The arrays are stored as read-only
    float copies; the constructor checks shapes, symmetry and definiteness.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg. Symmetric positive definite.
    C : array_like, shape (n, n)
        Viscous damping matrix, N·s/m. Symmetric positive semi-definite
        (need not be classical).
    K : array_like, shape (n, n)
        Stiffness matrix, N/m. Symmetric positive definite (the structure is
        supported against rigid-body motion).
    iota : array_like, shape (n,), optional
        Ground-motion influence vector (dimensionless): the displacement of
        each DOF for a unit ground displacement. Ones (a shear building) when
        omitted.
    dof_names : sequence of str, optional
        One unique name per DOF; ``"dof1"``, ``"dof2"``, … when omitted.
    supported : bool
        False for a computational substructure whose stiffness the physical
        part completes (seed 002's 9-storey benchmark less its DBF): K then
        need only be symmetric.

    Raises
    ------
    InputError
        When a matrix is not square, the shapes disagree, a matrix is not
        symmetric, M or K is not positive definite, C has a negative
        eigenvalue, or the names are not unique.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    iota: Optional[np.ndarray] = None
    dof_names: Optional[Sequence[str]] = None
    supported: bool = True

    def __post_init__(self) -> None:
        M = _as_matrix("M", self.M, "kg")
        n = M.shape[0]
        if n == 0:
            raise InputError("M must have at least one DOF, found shape (0, 0)")
        C = _as_matrix("C", self.C, "N·s/m", n)
        K = _as_matrix("K", self.K, "N/m", n)
        _check_symmetric("M", M, "kg")
        _check_symmetric("C", C, "N·s/m")
        _check_symmetric("K", K, "N/m")
        _check_positive_definite("M", M, "kg")
        if self.supported:
            _check_positive_definite("K", K, "N/m")
        _check_positive_semidefinite("C", C, "N·s/m")
        if self.iota is None:
            iota = np.ones(n)
        else:
            iota = np.array(self.iota, dtype=float).reshape(-1)
            if iota.shape != (n,):
                raise InputError(f"iota must have one entry per DOF: expected shape ({n},), found {np.shape(self.iota)}")
            if not np.all(np.isfinite(iota)):
                raise InputError("iota contains a NaN or infinite entry")
        if self.dof_names is None:
            names = tuple(f"dof{i + 1}" for i in range(n))
        else:
            if isinstance(self.dof_names, str):
                raise InputError(f"dof_names must be a sequence of {n} names, found the string {self.dof_names!r}")
            names = tuple(str(s) for s in self.dof_names)
            if len(names) != n:
                raise InputError(f"dof_names must have one name per DOF: expected {n}, found {len(names)}")
            if len(set(names)) != n:
                dup = sorted({s for s in names if names.count(s) > 1})
                raise InputError(f"dof_names must be unique, found repeated {dup}")
        for arr in (M, C, K, iota):
            arr.setflags(write=False)
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "iota", iota)
        object.__setattr__(self, "dof_names", names)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom (int)."""
        return self.M.shape[0]

    def dof_index(self, dof: DofSelector) -> int:
        """Index of one DOF given by its index or its name.

        Parameters
        ----------
        dof : int or str
            A DOF index (0-based, negative counts from the end) or a name from
            ``dof_names``.

        Returns
        -------
        int
            The 0-based index.

        Raises
        ------
        InputError
            For an unknown name or an index out of range.
        """
        n = self.n_dof
        if isinstance(dof, str):
            try:
                return self.dof_names.index(dof)
            except ValueError:
                raise InputError(f"unknown DOF {dof!r}: expected one of {list(self.dof_names)}") from None
        if isinstance(dof, (bool, np.bool_)) or not isinstance(dof, (int, np.integer)):
            raise InputError(f"a DOF is an index or a name, found {dof!r}")
        if not -n <= int(dof) < n:
            raise InputError(f"DOF index {dof} out of range for {n} DOFs (0 to {n - 1})")
        return int(dof) % n

    def dof_indices(self, dofs: Sequence[DofSelector]) -> np.ndarray:
        """Indices of several DOFs given by index or name (see :meth:`dof_index`).

        Parameters
        ----------
        dofs : sequence of int or str
            The DOFs; no repeats, at least one.

        Returns
        -------
        ndarray of int
            The 0-based indices, in the order given.

        Raises
        ------
        InputError
            For an empty selection, an unknown or repeated DOF.
        """
        if isinstance(dofs, (str, int, np.integer)):
            dofs = [dofs]
        idx = np.array([self.dof_index(d) for d in dofs], dtype=int)
        if idx.size == 0:
            raise InputError("the DOF selection is empty: give at least one DOF")
        if len(set(idx.tolist())) != idx.size:
            raise InputError(f"the DOF selection {list(dofs)} repeats a DOF")
        return idx

    def submatrix(self, dofs: Sequence[DofSelector]) -> "LinearStructure":
        """The sub-structure made of the rows and columns of some DOFs.

        The other DOFs are held fixed (zero displacement): this is the
        partition of a structure into substructures, not a condensation
        (see :mod:`vlab.hybrid.condensation` for that).

        Parameters
        ----------
        dofs : sequence of int or str
            DOF indices or names, in the order wanted.

        Returns
        -------
        LinearStructure
            M, C, K (kg, N·s/m, N/m) restricted to ``dofs``, with the matching
            ``iota`` entries and names.

        Raises
        ------
        InputError
            For an empty, repeated or unknown DOF.
        """
        idx = self.dof_indices(dofs)
        sel = np.ix_(idx, idx)
        return LinearStructure(
            self.M[sel], self.C[sel], self.K[sel], self.iota[idx], tuple(self.dof_names[i] for i in idx)
        )

    def modal_analysis(self):
        """Undamped natural frequencies and mass-normalised mode shapes.

        Returns
        -------
        freqs_hz : ndarray, shape (n,)
            Natural frequencies, Hz, ascending.
        shapes : ndarray, shape (n, n)
            Mode shapes as columns, Φᵀ M Φ = I (units 1/√kg).

        See Also
        --------
        modal_analysis
        """
        return modal_analysis(self.M, self.K)

    def damped_modes(self):
        """Natural frequencies and damping ratios from the state-space eigenvalues.

        Returns
        -------
        freqs_hz : ndarray
            Undamped natural frequency |λ|/2π of each mode, Hz, ascending.
        damping_ratios : ndarray
            Damping ratio −Re λ / |λ| of each mode (dimensionless).

        See Also
        --------
        damped_modes
        """
        return damped_modes(self.M, self.C, self.K)


def _positive_vector(name: str, value, unit: str, n: Optional[int], allow_zero: bool = False) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers ({unit}), found {value!r}") from None
    if arr.ndim > 1:
        raise InputError(f"{name} must be a 1-D sequence ({unit}), found shape {arr.shape}")
    if n is not None:
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        elif arr.shape != (n,):
            raise InputError(f"{name} must have {n} entries, one per storey ({unit}), found {arr.shape[0]}")
    arr = np.atleast_1d(arr)
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if np.any(bad):
        i = int(np.argmax(bad))
        need = "≥ 0" if allow_zero else "> 0"
        raise InputError(f"{name}[{i}] = {float(arr[i])!r} {unit}: every entry must be finite and {need}")
    return arr


def shear_building(masses, stiffnesses, dampers=None) -> LinearStructure:
    """A shear building: lumped floor masses joined by storey springs and dashpots.

    Floor 1 is the lowest mass above the ground; storey i joins floor i−1 to
    floor i (floor 0 is the ground). DOF i is the displacement of floor i+1
    relative to the ground; ``iota`` is all ones.

    Parameters
    ----------
    masses : sequence of float, shape (n,)
        Floor masses, kg, bottom to top; each > 0.
    stiffnesses : float or sequence of float, shape (n,)
        Storey stiffnesses, N/m, bottom to top; each > 0. A scalar is used
        for every storey.
    dampers : float or sequence of float, shape (n,), optional
        Storey dashpot coefficients, N·s/m, bottom to top; each ≥ 0. No
        damping when omitted (add it with a damping builder and
        :func:`dataclasses.replace`).

    Returns
    -------
    LinearStructure
        Tridiagonal M, C, K with DOF names ``floor1`` … ``floorN``.

    Raises
    ------
    InputError
        For a non-positive mass or stiffness, a negative dashpot or lengths
        that disagree.

    Examples
    --------
    >>> s = shear_building([70.0] * 4, 5e4, 187.0)
    >>> round(float(s.modal_analysis()[0][0]), 2)
    1.48
    """
    m = _positive_vector("masses", masses, "kg", None)
    n = m.size
    k = _positive_vector("stiffnesses", stiffnesses, "N/m", n)
    c = np.zeros(n) if dampers is None else _positive_vector("dampers", dampers, "N·s/m", n, allow_zero=True)
    return LinearStructure(np.diag(m), _chain(c), _chain(k), np.ones(n), tuple(f"floor{i + 1}" for i in range(n)))


def _chain(e: np.ndarray) -> np.ndarray:
    """Assemble storey elements e[i] (between floor i−1 and i) into a tridiagonal matrix."""
    n = e.size
    out = np.zeros((n, n))
    for i in range(n):
        out[i, i] += e[i]
        if i > 0:
            out[i - 1, i - 1] += e[i]
            out[i - 1, i] -= e[i]
            out[i, i - 1] -= e[i]
    return out


def modal_analysis(M, K):
    """Undamped natural frequencies and mass-normalised mode shapes.

    Solves K φ = ω² M φ.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg, symmetric positive definite.
    K : array_like, shape (n, n)
        Stiffness matrix, N/m, symmetric.

    Returns
    -------
    freqs_hz : ndarray, shape (n,)
        Natural frequencies ω/2π, Hz, ascending (a negative eigenvalue, an
        unstable mode, is reported as a negative frequency −√|ω²|/2π).
    shapes : ndarray, shape (n, n)
        Mode shapes as columns, scaled so that Φᵀ M Φ = I (units 1/√kg);
        the sign makes each shape's largest-magnitude entry positive.

    Raises
    ------
    InputError
        When M is not symmetric positive definite or K not symmetric.
    """
    M = _as_matrix("M", M, "kg")
    K = _as_matrix("K", K, "N/m", M.shape[0])
    _check_symmetric("M", M, "kg")
    _check_symmetric("K", K, "N/m")
    _check_positive_definite("M", M, "kg")
    lam, phi = scipy.linalg.eigh(K, M)
    for j in range(phi.shape[1]):
        i = int(np.argmax(np.abs(phi[:, j])))
        if phi[i, j] < 0:
            phi[:, j] = -phi[:, j]
    freqs = np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)
    return freqs, phi


def damped_modes(M, C, K):
    """Natural frequencies and damping ratios of a viscously damped structure.

    From the eigenvalues λ of the state matrix [[0, I], [−M⁻¹K, −M⁻¹C]];
    valid for non-classical damping. An underdamped mode is a complex pair
    λ = −ζω ± iω√(1−ζ²): its frequency is ω = |λ| and its damping ratio
    ζ = −Re λ/|λ|. Overdamped modes give two real eigenvalues; they are
    paired in order of magnitude (exact for one DOF) as ω = √(λ₁λ₂),
    ζ = −(λ₁+λ₂)/(2ω) ≥ 1.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg (invertible).
    C : array_like, shape (n, n)
        Damping matrix, N·s/m.
    K : array_like, shape (n, n)
        Stiffness matrix, N/m.

    Returns
    -------
    freqs_hz : ndarray, shape (n,)
        Undamped natural frequency ω/2π of each mode, Hz, ascending (not the
        damped frequency ω√(1−ζ²)/2π).
    damping_ratios : ndarray, shape (n,)
        Damping ratio of each mode, dimensionless (0.05 = 5 %).

    Raises
    ------
    InputError
        When the shapes disagree or M is singular.
    """
    M = _as_matrix("M", M, "kg")
    n = M.shape[0]
    C = _as_matrix("C", C, "N·s/m", n)
    K = _as_matrix("K", K, "N/m", n)
    try:
        MiK = np.linalg.solve(M, K)
        MiC = np.linalg.solve(M, C)
    except np.linalg.LinAlgError:
        raise InputError("M is singular: every DOF needs mass to compute damped modes") from None
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-MiK, -MiC]])
    lam = np.linalg.eigvals(A)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    is_real = np.abs(lam.imag) <= 1e-10 * scale
    cplx = lam[~is_real & (lam.imag > 0)]
    omegas = list(np.abs(cplx))
    zetas = list(-cplx.real / np.abs(cplx))
    mags = np.sort(-lam[is_real].real)  # real roots as decay rates, ascending
    # Pair the real roots of the overdamped modes in order of magnitude: the i-th slowest of the
    # slow half with the i-th slowest of the fast half (exact for one DOF, a heuristic beyond).
    k = mags.size // 2
    for r1, r2 in zip(mags[:k], mags[k:]):
        w = np.sqrt(max(r1 * r2, 0.0))
        omegas.append(w)
        zetas.append((r1 + r2) / (2.0 * w) if w > 0 else np.inf)
    omegas = np.array(omegas)
    zetas = np.array(zetas)
    order = np.argsort(omegas)
    return omegas[order] / (2.0 * np.pi), zetas[order]


def _zeta_pair(zeta) -> tuple:
    z = np.atleast_1d(np.array(zeta, dtype=float))
    if z.size == 1:
        z = np.array([z[0], z[0]])
    if z.shape != (2,) or not np.all(np.isfinite(z)) or np.any(z < 0):
        raise InputError(f"zeta must be a damping ratio ≥ 0 or a pair of them (dimensionless), found {zeta!r}")
    return float(z[0]), float(z[1])


def rayleigh_damping(M, K, zeta, freqs_hz=None) -> np.ndarray:
    """Rayleigh damping C = a0 M + a1 K with given damping at two frequencies.

    The damping ratio of a mode at ω is ζ(ω) = a0/(2ω) + a1 ω/2; a0 and a1
    are chosen so that ζ(ω_1) = ζ_1 and ζ(ω_2) = ζ_2.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg.
    K : array_like, shape (n, n)
        Stiffness matrix, N/m.
    zeta : float or (float, float)
        Damping ratio (dimensionless, 0.05 = 5 %) at both frequencies, or
        one per frequency.
    freqs_hz : (float, float), optional
        The two frequencies, Hz, distinct and > 0. Default: the natural
        frequencies of modes 1 and 2 (mode 1 twice for a single DOF, which
        splits ζ equally between mass and stiffness terms).

    Returns
    -------
    ndarray, shape (n, n)
        The damping matrix, N·s/m.

    Raises
    ------
    InputError
        For a negative damping ratio or frequencies that are not two
        distinct positive numbers (equal frequencies are allowed only with
        equal damping ratios).
    """
    M = _as_matrix("M", M, "kg")
    K = _as_matrix("K", K, "N/m", M.shape[0])
    z1, z2 = _zeta_pair(zeta)
    if freqs_hz is None:
        f = modal_analysis(M, K)[0]
        f1, f2 = (f[0], f[1]) if f.size > 1 else (f[0], f[0])
    else:
        try:
            f1, f2 = (float(v) for v in freqs_hz)
        except (TypeError, ValueError):
            raise InputError(f"freqs_hz must be two frequencies in Hz, found {freqs_hz!r}") from None
    if not (np.isfinite(f1) and np.isfinite(f2) and f1 > 0 and f2 > 0):
        raise InputError(f"freqs_hz must be two frequencies > 0 Hz, found ({f1!r}, {f2!r})")
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    if np.isclose(w1, w2, rtol=1e-12, atol=0.0):
        if z1 != z2:
            raise InputError(
                f"rayleigh_damping: two different damping ratios ({z1}, {z2}) need two distinct frequencies, "
                f"found {f1} Hz twice"
            )
        a0, a1 = z1 * w1, z1 / w1
    else:
        A = np.array([[1 / (2 * w1), w1 / 2], [1 / (2 * w2), w2 / 2]])
        a0, a1 = np.linalg.solve(A, [z1, z2])
    return a0 * M + a1 * K


def stiffness_proportional_damping(M, K, zeta, freq_hz=None) -> np.ndarray:
    """Stiffness-proportional damping C = (2ζ/ω) K, ζ exact at one frequency.

    A mode at ω then has ζ(ω) = ζ ω/ω_ref: damping grows with frequency,
    like storey dashpots in proportion to the storey springs.

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg (used only for the default frequency).
    K : array_like, shape (n, n)
        Stiffness matrix, N/m.
    zeta : float
        Damping ratio at ``freq_hz``, dimensionless, ≥ 0.
    freq_hz : float, optional
        Reference frequency, Hz, > 0. Default: the first natural frequency.

    Returns
    -------
    ndarray, shape (n, n)
        The damping matrix, N·s/m.

    Raises
    ------
    InputError
        For a negative damping ratio or a non-positive frequency.
    """
    M = _as_matrix("M", M, "kg")
    K = _as_matrix("K", K, "N/m", M.shape[0])
    z = float(zeta)
    if not np.isfinite(z) or z < 0:
        raise InputError(f"zeta must be a damping ratio ≥ 0 (dimensionless), found {zeta!r}")
    f = float(modal_analysis(M, K)[0][0]) if freq_hz is None else float(freq_hz)
    if not np.isfinite(f) or f <= 0:
        raise InputError(f"freq_hz must be > 0 Hz, found {freq_hz!r}")
    return (2.0 * z / (2.0 * np.pi * f)) * K


def modal_damping(M, K, zetas) -> np.ndarray:
    """Classical damping with a given damping ratio in every mode.

    C = M Φ diag(2 ζ_j ω_j) Φᵀ M with Φ the mass-normalised mode shapes, so
    that Φᵀ C Φ = diag(2 ζ_j ω_j).

    Parameters
    ----------
    M : array_like, shape (n, n)
        Mass matrix, kg.
    K : array_like, shape (n, n)
        Stiffness matrix, N/m.
    zetas : float or sequence of float, shape (n,)
        Damping ratio of each mode (dimensionless), ascending frequency
        order; a scalar applies to every mode.

    Returns
    -------
    ndarray, shape (n, n)
        The damping matrix, N·s/m (symmetric).

    Raises
    ------
    InputError
        For a negative ratio or a count that is not 1 or n.
    """
    M = _as_matrix("M", M, "kg")
    n = M.shape[0]
    K = _as_matrix("K", K, "N/m", n)
    z = np.atleast_1d(np.array(zetas, dtype=float))
    if z.size == 1:
        z = np.full(n, z[0])
    if z.shape != (n,):
        raise InputError(f"zetas must be one damping ratio or {n} (one per mode), found {z.size}")
    if not np.all(np.isfinite(z)) or np.any(z < 0):
        raise InputError(f"zetas must be damping ratios ≥ 0 (dimensionless), found {z.tolist()}")
    f, phi = modal_analysis(M, K)
    w = 2.0 * np.pi * f
    MP = M @ phi
    C = (MP * (2.0 * z * w)) @ MP.T
    return 0.5 * (C + C.T)
