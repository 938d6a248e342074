r"""The unified force-based formulation of real-time dynamic hybrid simulation (seed 000).

One formulation and one controller platform for pseudo-dynamic, effective-force,
shake-table and substructure tests (Shao & Reinhorn, "Unified force-based real
time dynamic hybrid simulation"; LABS.md, ub-3story). The whole model is split
into a *top computational*, a *middle experimental* and a *base computational*
substructure; a shake table and a force actuator share the load on the
experimental one.

Partition
---------
The whole structure is a shear chain, displacements relative to the ground:
``M ẍ + C ẋ + K x = −M ι ü_g``. Storey ``e`` (mass ``m2``, spring ``k2``, dashpot
``c2``, between floors 1 and 2 in the three-storey example) is built
physically; the floors below form the base substructure, those above the top
one (:func:`partition_shear_building`). With ``x21 = x2 − x1`` the drift of the
experimental storey, ``f21 = k2 x21 + c2 ẋ21`` its restoring force (the shear
measured at its base) and ``x_t`` the top floors relative to floor 2, the
whole equation of motion is exactly the three coupled equations

* base, relative to the ground, loaded at its top floor by the measured shear::

      M_b ẍ_b + C_b ẋ_b + K_b x_b = −M_b ι ü_g + e_1 f21,      ü1 = ẍ_b,1 + ü_g

* experimental storey, driven by the absolute acceleration ``ü1`` of floor 1
  and by the force of the top substructure::

      m2 ẍ21 + c2 ẋ21 + k2 x21 = −m2 ü1 + f_t                                  (E)

* top, relative to floor 2, base-excited by the absolute floor-2 acceleration
  ``ü2 = ü1 + ẍ21``::

      M_t ẍ_t + C_t ẋ_t + K_t x_t = −M_t ι ü2,   f_t = ιᵀ(K_t x_t + C_t ẋ_t)

  (``f_t = k3 x32 + c3 ẋ32`` for a one-storey top). Premultiplying the top
  equation by ``ιᵀ`` gives its momentum balance
  ``f_t = −ιᵀM_t ẍ_t − (ιᵀM_t ι) ü2``, used below.

Interface forces: ``f21`` acts on the base (up) and on floor 2 (down, the
restoring force); ``f_t`` acts on floor 2 (up) and on the top (down).

Mass splitting
--------------
Only the share ``1 − α_m`` of the experimental mass is built::

    m2^p = (1 − α_m) m2,      m2^v = α_m m2   (virtual; its inertia comes from the actuator)

Load splitting
--------------
On the built specimen, with the table's absolute acceleration ``ü_T`` and the
actuator force ``f_a`` on floor 2::

    m2^p ẍ21 + c2 ẋ21 + k2 x21 = −m2^p ü_T + f_a                               (P)

Writing ``m2 = m2^p + m2^v`` in (E) and collecting
``m2^v (ẍ21 + ü1) = m2^v ü2``, (E) is (P) exactly when::

    −m2^p ü_T + f_a = −m2^p ü1 − m2^v ü2 + f_t                                 (*)

The right-hand side has three loads. The base-acceleration load ``−m2^p ü1`` is
shared: the share ``α_l`` by the table, ``1 − α_l`` by the actuator. The top
force ``f_t`` is shared: ``α_p`` by the table, ``1 − α_p`` by the actuator. The
virtual inertia ``−m2^v ü2`` can only come from the actuator (a table
accelerates only mass that is on it). The table's share of the top force must
be applied as an *equivalent base acceleration* ``ü_eq``; a base acceleration
acts on the specimen as the inertia ``−m2^p ü_eq`` of the **physical** mass,
so ``−m2^p ü_eq = α_p f_t``::

    ü_eq = −α_p f_t / m2^p
    ü_T  = α_l ü1 − α_p f_t / m2^p                                           (table)
    f_a  = −(1 − α_l) m2^p ü1 − α_m m2 (ẍ21 + ü1) + (1 − α_p) f_t            (actuator)

Check: ``−m2^p ü_T + f_a = −α_l m2^p ü1 + α_p f_t − (1 − α_l) m2^p ü1 − m2^v ü2
+ (1 − α_p) f_t``, which is (*). (Dividing by the whole ``m2`` instead, as the
seed's slide writes ``m2·[α_l ü1 − α_p f_t/m2]``, is right only when
``α_m = 0`` — the seed's five cases never combine ``α_m > 0`` with
``α_l, α_p > 0`` — and otherwise changes the top coupling to ``(1 − α_m α_p) f_t``;
:func:`closed_loop_matrices` shows it.)

Special cases (the seed's table): ``α_m = 0, α_l = 1, α_p = 0`` is the dynamic
(shake-table substructure) test of seed 001 — the table reproduces ``ü1``, the
actuator applies ``f_t`` (:class:`vlab.hybrid.partition.ForceBasedPartition`);
``α_l = α_p = 0`` is an effective-force test (table at rest), with ``α_m > 0`` a
mass-split one; ``α_p > 0`` lets the table carry top force (quasi-dynamic);
``α_m → 1`` with ``α_l = α_p = 0`` is the pseudo-dynamic limit (no physical
mass: outside what a MuJoCo specimen can model, so ``α_m < 1`` here).

Estimating the virtual inertia
------------------------------
``ü2`` of the *whole* structure follows from Newton's law for floor 2,
``m2 ü2 = f_t − f21``, so ``−α_m m2 ü2 = −α_m (f_t − f21)``: the virtual
inertia comes from the computed top force and the measured shear
(``virtual_inertia="equilibrium"``, the default) and the actuator force reads
``f_a = −(1 − α_l) m2^p ü1 + (1 − α_p − α_m) f_t + α_m f21``. The alternative
from the measured acceleration (``"measured"``, ``ü2 = ẍ21,meas + ü1``) puts a
delayed acceleration feedback ``m2^p ẍ21(t) + α_m m2 ẍ21(t − τ) + …`` into the
loop: a neutral delay equation whose difference operator has roots
``e^{sτ} = −α_m m2 / m2^p``, unstable for every delay once
``α_m m2 > m2^p``, i.e. ``α_m > ½`` (case 1 has ``α_m = 0.77``). With the
equilibrium estimate the fed-back quantity is a restoring force, and its delay
adds the damping ``α_m k2 τ`` instead.

Coupling of the top
-------------------
Two equivalent ways to drive the top substructure (``top_coupling``):

* ``"displacement"`` (the seed's, ``m3 ẍ3 + c3 ẋ3 + k3 x3 = −m3 ü_g + k3 x2 +
  c3 ẋ2``): in ground-relative coordinates ``q_g = q + ι x2`` the top reads
  ``M_t q̈_g + C_t q̇_g + K_t q_g = −M_t ι ü_g + K_t ι x2 + C_t ι ẋ2`` (an exact
  change of variables, since ``ü2 = ü_g + ẍ2``), driven by the displacement
  ``x2 = x1 + x21`` and velocity of the experimental floor;
  ``f_t = (K_t ι)ᵀ(q_g − ι x2) + (C_t ι)ᵀ(q̇_g − ι ẋ2)``;
* ``"acceleration"`` (ForceBasedPartition's): relative coordinates, driven by
  ``ü2``.

Explicit time stepping
----------------------
At step ``n → n+1`` the targets are needed before the physics runs, but ``ü1``
and the equilibrium ``ü2`` at ``n+1`` depend on the shear ``f21(n+1)`` that is
measured only after it, and the displacement coupling on the drift
``x21(n+1)``. The partition extrapolates the measured shear and drift by a
polynomial through their newest samples (``force_extrapolation``: order 1 is
``2 f21(n) − f21(n−1)``, order 2 ``3 f21(n) − 3 f21(n−1) + f21(n−2)``, or least
squares over ``history_window`` samples, which lowers the noise gain); the
drift velocity is the polynomial's slope. The coupling error is then
``O(Δt²)`` or ``O(Δt³)``, below the central-difference integration error.
Predicted states ``x_{n+1}``, ``v_{n+1}`` come from the integrators' explicit
``predict``; ``ü1`` at ``n+1`` is the base equilibrium with them. On commit
the base takes the measured shear; the top takes the measured drift (its
velocity from the newest samples), or, with acceleration coupling,

    ü2 = ü_2,meas − ü_T + ü1

the measured absolute floor acceleration moved from the table's target
motion to the base substructure's (exact when the table tracks; with
``α_l = 1, α_p = 0`` and no base it is ForceBasedPartition's measured floor
acceleration). The alternative ``ẍ21,meas + ü1`` would carry the table's
tracking error in full above the storey's frequency, where the floor mass
does not follow the table (servo noise, oil-column ripple).

Table displacement
------------------
A table under displacement control needs ``u_T`` with ``ü_T`` its second
derivative. With the momentum balance of the top, ``−f_t = ιᵀM_t ẍ_t +
m_t ü2`` (``m_t = ιᵀM_t ι``), the table acceleration integrates in closed form::

    u_T = α_l u1 + (α_p / m2^p) (ιᵀM_t x_t + m_t u2),
    u1 = u_g + x_b,1,   u2 = u1 + x21

— drift-free given a drift-free ground displacement ``u_g`` (computed offline
from the record, :func:`vlab.loading.table.displacement_reference`); no
online double integration. With displacement coupling the bracket is
``ιᵀM_t q_g + m_t u_g``: a state of the top alone. (With acceleration
coupling the measured drift and the computed ``x_t`` enter separately and
must cancel above the top's frequencies, where the top floors stand still;
through a table with lag they do not: in ub-3story's realistic set-up a
table carrying top force (``α_p > 0``) diverged within 0.1 s that way — the
reason the displacement coupling is the default.)

Reduced top models
------------------
A larger top substructure may be condensed (:mod:`vlab.hybrid.condensation`):
``x_t ≈ T q``, ``M_r = TᵀM_tT`` … , ``ι_r = M_r⁻¹TᵀM_tι`` (:func:`reduce_top`).
The interface force is taken from the reduced model's own momentum balance,
``f_t = ι_rᵀ(K_r q + C_r q̇)``; the mass the reduced model does not carry,
``m_miss = ιᵀM_tι − ι_rᵀM_rι_r`` (zero for Guyan reduction onto masters that
contain the interface floor of a shear chain, the modal "missing mass"
otherwise), moves rigidly with floor 2 and is added to the virtual mass that
the actuator applies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.condensation import guyan, modal_reduction
from vlab.hybrid.integrators import integrator_commit, integrator_predict
from vlab.hybrid.structure import LinearStructure, shear_building
from vlab.jit import matvec, njit
from vlab.record import WritesColumns

__all__ = ["LoadSplit", "SEED_CASES", "ThreeWayPartition", "partition_shear_building",
           "ReducedTop", "reduce_top", "closed_loop_matrices", "UnifiedPartition",
           "unified_propose", "unified_commit", "unified_record"]


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, found {value!r}") from None
    if not np.isfinite(v):
        raise InputError(f"{name} must be finite, found {value!r}")
    return v


@dataclass(frozen=True)
class LoadSplit:
    """Mass and load splitting coefficients of the unified formulation.

    Parameters
    ----------
    alpha_m : float
        Virtual share of the experimental mass, ``0 ≤ α_m < 1`` (its inertia is
        applied by the actuator; ``1 − α_m`` is built).
    alpha_l : float
        Share of the base-acceleration load applied by the table, ``0 … 1``.
    alpha_p : float
        Share of the top force applied by the table (as an equivalent base
        acceleration), ``0 … 1``.

    Raises
    ------
    InputError
        For a coefficient outside its range.
    """

    alpha_m: float = 0.0
    alpha_l: float = 1.0
    alpha_p: float = 0.0

    def __post_init__(self):
        am = _finite("alpha_m", self.alpha_m)
        al = _finite("alpha_l", self.alpha_l)
        ap = _finite("alpha_p", self.alpha_p)
        if not 0.0 <= am < 1.0:
            raise InputError(f"alpha_m={self.alpha_m!r}: the virtual share of the mass must be "
                             "in [0, 1) (some mass must be built)")
        for name, v in (("alpha_l", al), ("alpha_p", ap)):
            if not 0.0 <= v <= 1.0:
                raise InputError(f"{name}={v!r}: the table's share must be in [0, 1]")
        object.__setattr__(self, "alpha_m", am)
        object.__setattr__(self, "alpha_l", al)
        object.__setattr__(self, "alpha_p", ap)

    @property
    def kind(self) -> str:
        """The test type of the seed's table (``dynamic``, ``effective-force`` …)."""
        if self.alpha_l == 1.0 and self.alpha_p == 0.0 and self.alpha_m == 0.0:
            return "dynamic"
        if self.alpha_l == 0.0 and self.alpha_p == 0.0:
            return "effective-force" if self.alpha_m == 0.0 else "mass-split effective-force"
        if self.alpha_p > 0.0:
            return "quasi-dynamic"
        return "shared"

    def masses(self, mass: float) -> tuple[float, float]:
        """Physical and virtual parts ``((1 − α_m) m, α_m m)`` of a mass, kg."""
        return (1.0 - self.alpha_m) * mass, self.alpha_m * mass

    def table_acceleration(self, base_acc: float, top_force: float, physical_mass: float) -> float:
        """Absolute table acceleration ``ü_T = α_l ü1 − α_p f_t / m^p``, m/s².

        Parameters
        ----------
        base_acc : float
            Absolute acceleration ``ü1`` of the floor under the specimen, m/s².
        top_force : float
            Force ``f_t`` of the top substructure on the specimen's floor, N.
        physical_mass : float
            Built mass ``m^p``, kg (> 0).
        """
        return self.alpha_l * base_acc - self.alpha_p * top_force / physical_mass

    def actuator_force(self, base_acc: float, floor_acc: float, top_force: float,
                       physical_mass: float, virtual_mass: float) -> float:
        """Actuator force ``−(1 − α_l) m^p ü1 − m^v ü2 + (1 − α_p) f_t``, N.

        Parameters
        ----------
        base_acc : float
            ``ü1``, m/s².
        floor_acc : float
            Absolute acceleration ``ü2`` of the specimen's floor in the whole
            structure (measured or estimated), m/s².
        top_force : float
            ``f_t``, N.
        physical_mass, virtual_mass : float
            ``m^p`` and ``m^v = α_m m`` (plus any missing mass of a reduced
            top model), kg.
        """
        return (-(1.0 - self.alpha_l) * physical_mass * base_acc - virtual_mass * floor_acc
                + (1.0 - self.alpha_p) * top_force)


#: The five cases of the seed's proof-of-concept test.
SEED_CASES: dict[int, LoadSplit] = {
    1: LoadSplit(0.77, 0.0, 0.0),
    2: LoadSplit(0.0, 0.5, 0.5),
    3: LoadSplit(0.0, 1.0, 1.0),
    4: LoadSplit(0.0, 0.0, 0.0),
    5: LoadSplit(0.0, 1.0, 0.0),
}


@dataclass(frozen=True, eq=False)
class ThreeWayPartition:
    """A shear chain split into base, experimental storey and top.

    Attributes
    ----------
    whole : LinearStructure
        The whole structure, relative to the ground.
    base : LinearStructure or None
        Floors below the experimental storey, relative to the ground (None when
        the experimental storey stands on the ground).
    mass, stiffness, damping : float
        The experimental storey: floor mass (kg), storey spring (N/m) and
        dashpot (N·s/m).
    top : LinearStructure
        Floors above, relative to the experimental floor.
    n_base : int
        Number of base floors (the experimental floor is floor ``n_base + 1``).
    """

    whole: LinearStructure
    base: Optional[LinearStructure]
    mass: float
    stiffness: float
    damping: float
    top: LinearStructure
    n_base: int

    @property
    def experimental_floor(self) -> int:
        """1-based number of the experimental floor in the whole structure."""
        return self.n_base + 1

    def interface_forces(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shear ``f21`` of the experimental storey and top force ``f_t`` for whole states.

        Parameters
        ----------
        x, v : ndarray, shape (n_steps, n_dof) or (n_dof,)
            Displacements (m) and velocities (m/s) of the whole structure
            relative to the ground.

        Returns
        -------
        (f21, f_t) : tuple of ndarray
            N.
        """
        x = np.atleast_2d(x)
        v = np.atleast_2d(v)
        e = self.n_base
        below = (lambda a: a[:, e - 1]) if e > 0 else (lambda a: 0.0)
        d, dv = x[:, e] - below(x), v[:, e] - below(v)
        f21 = self.stiffness * d + self.damping * dv
        kt = self.top.K @ self.top.iota
        ct = self.top.C @ self.top.iota
        rel_x = x[:, e + 1:] - x[:, [e]]
        rel_v = v[:, e + 1:] - v[:, [e]]
        return f21, rel_x @ kt + rel_v @ ct


def partition_shear_building(masses: Sequence[float], stiffnesses: Sequence[float],
                             dampers: Sequence[float], experimental_storey: int) -> ThreeWayPartition:
    """Split a shear building at one experimental storey.

    Storey ``j`` (1-based) joins floors ``j − 1`` and ``j`` (floor 0 the ground)
    with ``stiffnesses[j−1]`` and ``dampers[j−1]``; floor ``j`` has
    ``masses[j−1]``. The experimental substructure is storey ``e`` with floor
    ``e``; the base is storeys and floors ``1 … e−1``, the top ``e+1 … n``.

    Parameters
    ----------
    masses, stiffnesses, dampers : sequence of float
        Floor masses (kg), storey stiffnesses (N/m) and storey dashpots (N·s/m).
    experimental_storey : int
        ``e``, 1 ≤ e < n (a top substructure is required).

    Returns
    -------
    ThreeWayPartition

    Raises
    ------
    InputError
        For an experimental storey outside ``1 … n−1``.
    """
    m = np.asarray(masses, float)
    k = np.asarray(stiffnesses, float)
    c = np.asarray(dampers, float)
    n = m.size
    e = int(experimental_storey)
    if not 1 <= e < n:
        raise InputError(f"experimental_storey={experimental_storey!r}: expected 1 … {n - 1} "
                         "(a storey with floors above it)")
    whole = shear_building(m, k, c)
    base = shear_building(m[:e - 1], k[:e - 1], c[:e - 1]) if e > 1 else None
    top = shear_building(m[e:], k[e:], c[e:])
    return ThreeWayPartition(whole, base, float(m[e - 1]), float(k[e - 1]), float(c[e - 1]),
                             top, e - 1)


@dataclass(frozen=True, eq=False)
class ReducedTop:
    """A (possibly condensed) top substructure with its interface quantities.

    Attributes
    ----------
    full : LinearStructure
        The top substructure as partitioned (relative to the experimental floor).
    structure : LinearStructure
        The model that is integrated (``full`` itself, or its reduction).
    T : ndarray, shape (n_full, n_r)
        ``x_full = T q`` (identity for ``full``).
    kind : str
        ``full``, ``guyan`` or ``modal``.
    force_stiffness, force_damping : ndarray, shape (n_r,)
        ``K_r ι_r`` and ``C_r ι_r``: ``f_t = force_stiffnessᵀ q + force_dampingᵀ q̇``, N.
    momentum : ndarray, shape (n_r,)
        ``M_r ι_r`` (kg): ``ιᵀM_t x_t ≈ momentumᵀ q``.
    carried_mass : float
        ``ι_rᵀ M_r ι_r``, kg.
    missing_mass : float
        ``ιᵀ M_t ι − ι_rᵀ M_r ι_r`` ≥ 0, kg (moves rigidly with the interface floor).
    """

    full: LinearStructure
    structure: LinearStructure
    T: np.ndarray
    kind: str
    force_stiffness: np.ndarray
    force_damping: np.ndarray
    momentum: np.ndarray
    carried_mass: float
    missing_mass: float


def reduce_top(top: LinearStructure, kind: str = "full", n_keep: Optional[int] = None) -> ReducedTop:
    """The top substructure as integrated: full, Guyan-condensed or modal.

    Parameters
    ----------
    top : LinearStructure
        The top substructure, relative to the experimental floor (DOF 0 is the
        floor next to it).
    kind : {"full", "guyan", "modal"}
        ``guyan``: static condensation onto ``n_keep`` master floors evenly
        spread from the interface floor (always a master) to the roof;
        ``modal``: the first ``n_keep`` undamped modes.
    n_keep : int, optional
        Retained DOFs (masters or modes); required for ``guyan`` and ``modal``.

    Returns
    -------
    ReducedTop

    Raises
    ------
    InputError
        For an unknown kind or a bad ``n_keep``.
    """
    n = top.n_dof
    if kind == "full":
        red, T = top, np.eye(n)
    elif kind in ("guyan", "modal"):
        if n_keep is None or not isinstance(n_keep, (int, np.integer)) or not 1 <= n_keep <= n:
            raise InputError(f"top model {kind!r}: retained DOFs {n_keep!r} must be 1 … {n}")
        if kind == "guyan":
            masters = sorted({int(round(v)) for v in np.linspace(0, n - 1, int(n_keep))})
            red, T = guyan(top, masters)
        else:
            red, T = modal_reduction(top, int(n_keep))
    else:
        raise InputError(f"top model {kind!r}: expected full, guyan or modal")
    iota = red.iota
    kf = red.K @ iota
    cf = red.C @ iota
    mom = red.M @ iota
    carried = float(iota @ mom)
    total = float(top.iota @ top.M @ top.iota)
    missing = max(0.0, total - carried)
    if missing < 1e-9 * total:
        missing = 0.0
    return ReducedTop(top, red, T, kind, kf, cf, mom, carried, missing)


def _ls_weights(order: int, window: int, x: float, deriv: int = 0) -> np.ndarray:
    """Weights (newest sample first) of a least-squares polynomial's value or slope at ``x``.

    The polynomial of degree ``order`` fitted to the samples at nodes
    ``0, −1, …, −(window−1)`` (steps), evaluated at ``x`` steps (``deriv=1``:
    its derivative, per step). ``window = order + 1`` is Lagrange
    interpolation: ``order 2, x = 1`` gives ``(3, −3, 1)``.
    """
    nodes = -np.arange(window, dtype=float)
    V = np.vander(nodes, order + 1, increasing=True)
    k = np.arange(order + 1)
    if deriv == 0:
        v = x ** k
    else:
        v = np.where(k >= 1, k * float(x) ** np.maximum(k - 1, 0), 0.0)
    return np.linalg.lstsq(V, np.eye(window), rcond=None)[0].T @ v


def closed_loop_matrices(partition: ThreeWayPartition, split: LoadSplit,
                         equivalent_mass: Optional[float] = None):
    """The ideal hybrid system as one linear system: base, loaded specimen, top.

    The built specimen (mass ``m^p``) is loaded by the table acceleration and
    the actuator force that :class:`LoadSplit` computes from the exact
    ``ü1``, ``ü2`` and ``f_t`` of the coupled system (no delay, no error); the
    result is written ``𝕄 q̈ + ℂ q̇ + 𝕂 q = b ü_g`` in ``q = [x_b, x21, x_t]``.
    Its eigenvalues equal those of the whole structure exactly when the
    formulation is right.

    Parameters
    ----------
    partition : ThreeWayPartition
    split : LoadSplit
    equivalent_mass : float, optional
        The mass the table's share of the top force is divided by (default:
        the physical mass ``m^p``, as derived; pass ``partition.mass`` for the
        seed slide's literal ``m2``).

    Returns
    -------
    (Mq, Cq, Kq, b) : tuple of ndarray
        Unsymmetric matrices (kg, N·s/m, N/m) and the ground load vector (kg).
    """
    m_p, m_v = split.masses(partition.mass)
    m_eq = m_p if equivalent_mass is None else float(equivalent_mass)
    base, top = partition.base, partition.top
    nb = 0 if base is None else base.n_dof
    nt = top.n_dof
    n = nb + 1 + nt
    Mq, Cq, Kq = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    b = np.zeros(n)
    i2 = nb
    k2, c2 = partition.stiffness, partition.damping
    if base is not None:
        sl = slice(0, nb)
        Mq[sl, sl], Cq[sl, sl], Kq[sl, sl] = base.M, base.C, base.K
        b[sl] = -(base.M @ base.iota)
        Kq[nb - 1, i2] -= k2
        Cq[nb - 1, i2] -= c2
    # Linear load-division functions, evaluated on unit inputs (ü1, ü2, f_t).
    def coeffs(fun):
        return np.array([fun(1.0, 0.0, 0.0), fun(0.0, 1.0, 0.0), fun(0.0, 0.0, 1.0)])
    table = coeffs(lambda a1, a2, ft: split.table_acceleration(a1, ft, m_eq))
    act = coeffs(lambda a1, a2, ft: split.actuator_force(a1, a2, ft, m_p, m_v))
    # m^p ẍ21 + k2 x21 + c2 ẋ21 + m^p ü_T − f_a = 0 with ü_T, f_a linear in (ü1, ü2, f_t).
    load = m_p * table - act                      # coefficients of (ü1, ü2, f_t)
    # ü1 = e_b·q̈ + ü_g, ü2 = ü1 + ẍ21, f_t = kfᵀ x_t + cfᵀ ẋ_t
    row = np.zeros(n)
    row[i2] = m_p + load[1]
    if base is not None:
        row[nb - 1] += load[0] + load[1]
    Mq[i2] = row
    b[i2] = -(load[0] + load[1])
    Kq[i2, i2] += k2
    Cq[i2, i2] += c2
    kf, cf = top.K @ top.iota, top.C @ top.iota
    ts = slice(nb + 1, n)
    Kq[i2, ts] += load[2] * kf
    Cq[i2, ts] += load[2] * cf
    Mq[ts, ts], Cq[ts, ts], Kq[ts, ts] = top.M, top.C, top.K
    mi = top.M @ top.iota
    Mq[ts, i2] += mi
    if base is not None:
        Mq[ts, nb - 1] += mi
    b[ts] = -mi
    return Mq, Cq, Kq, b


class UnifiedPartition(WritesColumns):
    """The unified partition in the RTHS loop: computed base and top, two loading channels.

    Channels: ``table`` (target: the table's absolute acceleration ``ü_T``,
    m/s²) and ``actuator`` (target: the actuator force ``f_a``, N). The
    interface measurements (``commit``) are ``[ü_2, f21, x21]``: the
    specimen floor's absolute acceleration, the shear at the specimen's base
    and the storey drift (m/s², N, m).

    Parameters
    ----------
    split : LoadSplit
    mass : float
        The whole experimental floor mass ``m2``, kg.
    top : ReducedTop or LinearStructure
        The top substructure (a LinearStructure is used in full).
    top_integrator : vlab.hybrid.integrators.Integrator
        Integrator of ``top.structure`` at the loop step.
    ground_acc : ndarray
        Ground acceleration at every loop step, m/s² (one more sample than steps).
    base : LinearStructure, optional
        The base substructure (relative to the ground); None: the specimen
        stands on the ground and ``ü1 = ü_g``.
    base_integrator : Integrator, optional
        Required with ``base``.
    physical_mass : float, optional
        The mass the formulation assumes built, kg (default ``(1 − α_m) m2``).
    ground_disp : ndarray, optional
        Drift-free ground displacement at every loop step, m; enables the
        table displacement reference :attr:`table_disp`.
    force_extrapolation : int
        Order (0, 1 or 2) of the polynomial through the measured shear and
        drift that extrapolates them to the end of the step (0 holds the last
        sample; the drift's velocity uses at least order 1).
    history_window : int
        Samples the polynomial is fitted to by least squares
        (``order + 1`` … 16; ``order + 1`` is the Lagrange extrapolation, more
        samples lower the noise gain of the drift's velocity).
    virtual_inertia : {"equilibrium", "measured"}
        How ``ü2`` of the virtual inertia is estimated (module docstring).
    top_coupling : {"displacement", "acceleration"}
        How the top is driven (module docstring): by the displacement and
        velocity of the experimental floor (the seed's), or by its absolute
        acceleration (ForceBasedPartition's).

    Attributes
    ----------
    table_disp, table_disp_state : float
        Table displacement reference for the end of the step and its part that
        does not come from the ground displacement, m.
    table_ground_weight : float
        ``table_disp = table_ground_weight·u_g + table_disp_state``.
    """

    channels = ("table", "actuator")

    def __init__(self, split: LoadSplit, mass: float, top, top_integrator, ground_acc: np.ndarray,
                 base: Optional[LinearStructure] = None, base_integrator=None,
                 physical_mass: Optional[float] = None, ground_disp: Optional[np.ndarray] = None,
                 force_extrapolation: int = 2, virtual_inertia: str = "equilibrium",
                 top_coupling: str = "displacement", history_window: int = 3):
        if not isinstance(split, LoadSplit):
            raise InputError(f"split must be a LoadSplit, found {type(split).__name__}")
        if isinstance(top, LinearStructure):
            top = reduce_top(top, "full")
        self.split = split
        self.top = top
        self.top_integrator = top_integrator
        self.base = base
        self.base_integrator = base_integrator
        if (base is None) != (base_integrator is None):
            raise InputError("give the base substructure and its integrator together")
        self.mass = _finite("mass", mass)
        m_p, m_v = split.masses(self.mass)
        if physical_mass is not None:
            m_p = _finite("physical_mass", physical_mass)
        if m_p <= 0:
            raise InputError(f"physical mass {m_p!r} kg must be > 0")
        self.m_p = m_p
        #: virtual mass applied by the actuator: α_m m2 plus the top model's missing mass
        self.m_v = m_v + top.missing_mass
        #: the floor mass of the whole structure as the formulation sees it
        self.m_total = self.mass + top.missing_mass
        if force_extrapolation not in (0, 1, 2):
            raise InputError(f"force_extrapolation={force_extrapolation!r}: expected 0, 1 or 2")
        order = int(force_extrapolation)
        vorder = max(order, 1)
        if not (isinstance(history_window, (int, np.integer))
                and vorder + 1 <= history_window <= 16):
            raise InputError(f"history_window={history_window!r}: expected {vorder + 1} … 16 "
                             "samples")
        W = int(history_window)
        dt = float(top_integrator.dt)
        self.dt = dt
        # value at n+1 (predict), velocity at n+1 from the history (predict) and from the
        # history with the newest sample (commit); weights newest first, per second
        weights = np.zeros((3, W))
        if order == 0:
            weights[0, 0] = 1.0
        else:
            weights[0] = _ls_weights(order, W, 1.0)
        weights[1] = _ls_weights(vorder, W, 1.0, 1) / dt
        weights[2] = _ls_weights(vorder, W, 0.0, 1) / dt
        self._weights = weights
        if virtual_inertia not in ("equilibrium", "measured"):
            raise InputError(f"virtual_inertia={virtual_inertia!r}: expected equilibrium or measured")
        self._equilibrium = virtual_inertia == "equilibrium"
        if top_coupling not in ("displacement", "acceleration"):
            raise InputError(f"top_coupling={top_coupling!r}: expected displacement or acceleration")
        self.top_coupling = top_coupling
        self._disp = top_coupling == "displacement"
        self.ground_acc = np.ascontiguousarray(ground_acc, dtype=float)
        self.ground_disp = None if ground_disp is None else np.ascontiguousarray(ground_disp,
                                                                                 dtype=float)
        st = top.structure
        self._iota_r = np.ascontiguousarray(st.iota, dtype=float)
        self._top_load_vec = -(st.M @ st.iota)
        self._top_load = np.zeros(st.n_dof)
        self._kf = np.ascontiguousarray(top.force_stiffness, dtype=float)
        self._cf = np.ascontiguousarray(top.force_damping, dtype=float)
        self._kfi = float(self._kf @ self._iota_r)
        self._cfi = float(self._cf @ self._iota_r)
        self._mom = np.ascontiguousarray(top.momentum, dtype=float)
        self._T = np.ascontiguousarray(top.T, dtype=float)
        self._tmp = np.zeros(st.n_dof)
        self._xt_full = np.zeros(self._T.shape[0])
        self._at_full = np.zeros(self._T.shape[0])
        b_minv_ii = b_grow = b_iota = 0.0
        b_krow = b_crow = base_load_vec = base_iota = np.zeros(0)
        bi = 0
        if base is not None:
            bi = base.n_dof - 1
            Minv = np.linalg.inv(base.M)
            b_minv_ii = float(Minv[bi, bi])
            b_krow = np.ascontiguousarray(Minv[bi] @ base.K)
            b_crow = np.ascontiguousarray(Minv[bi] @ base.C)
            b_grow = float(Minv[bi] @ (-(base.M @ base.iota)))
            b_iota = float(base.iota[bi])
            base_load_vec = -(base.M @ base.iota)
            base_iota = np.ascontiguousarray(base.iota, dtype=float)
            self.n_base = base.n_dof
            base_integrator.reset()
        else:
            self.n_base = 0
        self._bi = bi
        self._base_load = np.zeros(self.n_base)
        top_integrator.reset()
        self.table_ground_weight = split.alpha_l + split.alpha_p * top.carried_mass / m_p
        #: measured history, newest first: row 0 the shear f21 (N), row 1 the drift x21 (m)
        self._history = np.zeros((2, W))
        self._f21, self._x21 = self._history[0], self._history[1]
        #: the step's quantities, in the order of :data:`_SIGNALS`
        self._signals = np.zeros(len(_SIGNALS))
        coef = np.array([self.m_p, self.m_v, self.m_total, split.alpha_l, split.alpha_p,
                         self.table_ground_weight, self._kfi, self._cfi, top.carried_mass,
                         b_grow, b_minv_ii, b_iota])
        flags = np.array([base is not None, self._disp, self._equilibrium,
                          ground_disp is not None, bi, self.n_base], dtype=np.int64)
        no_integrator = (np.zeros((0, 0)), np.zeros((0, 0))) + (np.zeros(0),) * 5
        #: what :func:`unified_propose`, :func:`unified_commit` and :func:`unified_record` take
        self.kernel = (coef, flags, self._weights, self._history, self._signals, self.ground_acc,
                       self.ground_disp if ground_disp is not None else np.zeros(1),
                       self._kf, self._cf, self._mom, self._T, self._iota_r,
                       self._top_load_vec, self._top_load, self._tmp, self._xt_full,
                       self._at_full, top_integrator.kernel,
                       b_krow, b_crow, base_load_vec, self._base_load, base_iota,
                       base_integrator.kernel if base is not None else no_integrator)
        self._cols: list[int] = []

    rel_acc = property(lambda self: float(self._signals[_REL_ACC]),
                       doc="Measured relative acceleration of the specimen's floor, m/s².")
    base_acc = property(lambda self: float(self._signals[_BASE_ACC]),
                        doc="Absolute acceleration ``ü1`` under the specimen, m/s².")
    floor_acc = property(lambda self: float(self._signals[_FLOOR_ACC]),
                         doc="Absolute acceleration ``ü2`` of the specimen's floor, m/s².")
    floor_disp = property(lambda self: float(self._signals[_FLOOR_DISP]),
                          doc="Displacement ``x2`` of the specimen's floor, m.")
    top_force = property(lambda self: float(self._signals[_TOP_FORCE]),
                         doc="Top force ``f_t`` of the step's targets, N.")
    shear_pred = property(lambda self: float(self._signals[_SHEAR_PRED]),
                          doc="Extrapolated shear ``f21`` of the step's targets, N.")
    table_target = property(lambda self: float(self._signals[_TABLE_TARGET]),
                            doc="Table acceleration target ``ü_T``, m/s².")
    force_target = property(lambda self: float(self._signals[_FORCE_TARGET]),
                            doc="Actuator force target ``f_a``, N.")
    table_disp = property(lambda self: float(self._signals[_TABLE_DISP]),
                          doc="Table displacement reference, m.")
    table_disp_state = property(lambda self: float(self._signals[_TABLE_DISP_STATE]),
                                doc="Part of the table reference not from the ground, m.")

    # --- record layout --------------------------------------------------------------------
    def floor_names(self) -> tuple[list[int], int, list[int]]:
        """1-based floor numbers: base floors, the experimental floor, top floors."""
        nb = self.n_base
        return list(range(1, nb + 1)), nb + 1, list(range(nb + 2, nb + 2 + self._T.shape[0]))

    def columns(self) -> list[str]:
        """Record columns this partition writes."""
        cols = ["ground_acc", "interface.base_acc", "interface.floor_acc", "interface.top_force",
                "interface.shear", "interface.shear_pred", "interface.drift", "interface.rel_acc",
                "unified.table_acc", "unified.actuator_force", "unified.table_disp"]
        base, _, top = self.floor_names()
        for f in base:
            cols += [f"base.floor{f}.disp", f"base.floor{f}.abs_acc"]
        for f in top:
            cols += [f"top.floor{f}.rel_disp", f"top.floor{f}.rel_acc"]
        return cols

    # --- the loop (the arithmetic is in the kernels below) ---------------------------------
    def propose(self, n: int, targets: np.ndarray) -> None:
        """Targets for the end of step ``n``: table acceleration and actuator force.

        Parameters
        ----------
        n : int
            Step index (targets for ``t = (n+1)·Δt``).
        targets : ndarray, shape (2,)
            Filled with ``[ü_T, f_a]`` (m/s², N).
        """
        unified_propose(self.kernel, n, targets)

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Finish the step with the measurements ``[ü_2, f21, x21]`` (m/s², N, m).

        Parameters
        ----------
        n : int
            Step index.
        interface : ndarray, shape (3,)
        """
        unified_commit(self.kernel, n, np.asarray(interface, dtype=float))

    def record(self, n: int, row: np.ndarray) -> None:
        """Interface quantities, targets and the computed floors of step ``n``.

        Top floors are written relative to the experimental floor (m, m/s²).

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of step ``n``.
        """
        unified_record(self.kernel, self._record_columns, n, row)


#: the step's quantities of :class:`UnifiedPartition` (its ``_signals``), in order
_SIGNALS = ("rel_acc", "base_acc", "floor_acc", "floor_disp", "top_force", "shear_pred",
            "table_target", "force_target", "table_disp", "table_disp_state")
(_REL_ACC, _BASE_ACC, _FLOOR_ACC, _FLOOR_DISP, _TOP_FORCE, _SHEAR_PRED, _TABLE_TARGET,
 _FORCE_TARGET, _TABLE_DISP, _TABLE_DISP_STATE) = range(len(_SIGNALS))
#: indices of the table displacement reference and of its state-dependent part in the
#: partition's signals (for compiled steps)
TABLE_DISP, TABLE_DISP_STATE = _TABLE_DISP, _TABLE_DISP_STATE


@njit
def unified_propose(partition, n: int, targets) -> None:
    """:meth:`UnifiedPartition.propose` (a kernel): targets ``[ü_T, f_a]`` for the end of step ``n``.

    Extrapolated shear and drift, the integrators' predictions, the top force,
    the load split and the table's displacement reference.

    Parameters
    ----------
    partition : tuple
        :attr:`UnifiedPartition.kernel`; its signals and integrator predictions are updated.
    n : int
        Step index.
    targets : ndarray, shape (2,)
        Filled (m/s², N).
    """
    (coef, flags, weights, history, sig, ground_acc, ground_disp, kf, cf, mom, _T, _iota_r,
     _top_load_vec, _top_load, _tmp, _xt_full, _at_full, top_int,
     b_krow, b_crow, _base_load_vec, _base_load, _base_iota, base_int) = partition
    m_p, m_v, m_total, alpha_l, alpha_p = coef[0], coef[1], coef[2], coef[3], coef[4]
    h, hx = history[0], history[1]
    f21 = 0.0
    x21 = 0.0
    for j in range(h.size):
        f21 += weights[0, j] * h[j]
        x21 += weights[0, j] * hx[j]
    ag = ground_acc[n + 1]
    if flags[0]:                                  # the base: its equilibrium at n+1
        integrator_predict(base_int)
        nb, bi = flags[5], flags[4]
        pred = base_int[4]
        rel = coef[9] * ag + coef[10] * f21 - _dot(b_crow, pred, nb) - _dot(b_krow, pred, 0)
        a1 = rel + coef[11] * ag
        x1 = pred[bi]
        v1 = pred[nb + bi]
    else:
        a1 = ag
        x1 = 0.0
        v1 = 0.0
    integrator_predict(top_int)
    pt = top_int[4]
    nt = kf.size
    ft = _dot(kf, pt, 0) + _dot(cf, pt, nt)
    if flags[1]:                                  # displacement coupling
        v21 = 0.0
        for j in range(hx.size):
            v21 += weights[1, j] * hx[j]
        ft -= coef[6] * (x1 + x21) + coef[7] * (v1 + v21)
    if flags[2]:                                  # equilibrium estimate of ü2
        a2 = (ft - f21) / m_total
    else:
        a2 = sig[_REL_ACC] + a1
    table_target = alpha_l * a1 - alpha_p * ft / m_p
    force_target = (-(1.0 - alpha_l) * m_p * a1 - m_v * a2 + (1.0 - alpha_p) * ft)
    sig[_TABLE_TARGET] = table_target
    sig[_FORCE_TARGET] = force_target
    sig[_TOP_FORCE] = ft
    sig[_SHEAR_PRED] = f21
    if flags[3]:                                  # the table's displacement reference
        top_part = _dot(mom, pt, 0)
        if not flags[1]:
            top_part += coef[8] * (x1 + x21)
        state = alpha_l * x1 + alpha_p / m_p * top_part
        sig[_TABLE_DISP_STATE] = state
        sig[_TABLE_DISP] = coef[5] * ground_disp[n + 1] + state
    targets[0] = table_target
    targets[1] = force_target


@njit
def unified_commit(partition, n: int, interface) -> None:
    """:meth:`UnifiedPartition.commit` (a kernel): the integrators take the measurements.

    Parameters
    ----------
    partition : tuple
        :attr:`UnifiedPartition.kernel`; integrators, signals and history advanced.
    n : int
        Step index.
    interface : ndarray, shape (3,)
        ``[ü_2, f21, x21]`` measured (m/s², N, m).
    """
    (coef, flags, weights, history, sig, ground_acc, _ground_disp, kf, cf, _mom, _T, _iota_r,
     top_load_vec, top_load, _tmp, _xt_full, _at_full, top_int,
     _b_krow, _b_crow, base_load_vec, base_load, _base_iota, base_int) = partition
    floor_acc, f21, x21 = interface[0], interface[1], interface[2]
    rel_acc = floor_acc - sig[_TABLE_TARGET]
    ag = ground_acc[n + 1]
    if flags[0]:
        nb, bi = flags[5], flags[4]
        for i in range(nb):
            base_load[i] = base_load_vec[i] * ag
        base_load[bi] += f21
        integrator_commit(base_int, base_load)
        state = base_int[2]                     # [x | v | a …]
        a1 = state[2 * nb + bi] + coef[11] * ag
        x1 = state[bi]
        v1 = state[nb + bi]
    else:
        a1 = ag
        x1 = 0.0
        v1 = 0.0
    a2 = rel_acc + a1
    h, hx = history[0], history[1]
    if flags[1]:
        v21 = weights[2, 0] * x21
        for j in range(1, hx.size):
            v21 += weights[2, j] * hx[j - 1]
        x2 = x1 + x21
        v2 = v1 + v21
        for i in range(top_load.size):
            top_load[i] = top_load_vec[i] * ag + kf[i] * x2 + cf[i] * v2
    else:
        for i in range(top_load.size):
            top_load[i] = top_load_vec[i] * a2
    integrator_commit(top_int, top_load)
    sig[_BASE_ACC] = a1
    sig[_FLOOR_ACC] = a2
    sig[_REL_ACC] = rel_acc
    sig[_FLOOR_DISP] = x1 + x21
    for j in range(h.size - 1, 0, -1):
        h[j] = h[j - 1]
        hx[j] = hx[j - 1]
    h[0] = f21
    hx[0] = x21


@njit
def unified_record(partition, cols, n: int, row) -> None:
    """:meth:`UnifiedPartition.record` (a kernel): interface, targets and computed floors.

    Parameters
    ----------
    partition : tuple
        :attr:`UnifiedPartition.kernel`.
    cols : ndarray of int
        The record columns of :meth:`UnifiedPartition.columns`.
    n : int
        Step index.
    row : ndarray
        The record's row of step ``n``.
    """
    (_coef, flags, _weights, history, sig, ground_acc, _ground_disp, _kf, _cf, _mom, T, iota_r,
     _top_load_vec, _top_load, tmp, xt_full, at_full, top_int,
     _b_krow, _b_crow, _base_load_vec, _base_load, base_iota, base_int) = partition
    ag = ground_acc[n + 1]
    row[cols[0]] = ag
    row[cols[1]] = sig[_BASE_ACC]
    row[cols[2]] = sig[_FLOOR_ACC]
    row[cols[3]] = sig[_TOP_FORCE]
    row[cols[4]] = history[0, 0]
    row[cols[5]] = sig[_SHEAR_PRED]
    row[cols[6]] = history[1, 0]
    row[cols[7]] = sig[_REL_ACC]
    row[cols[8]] = sig[_TABLE_TARGET]
    row[cols[9]] = sig[_FORCE_TARGET]
    row[cols[10]] = sig[_TABLE_DISP]
    k = 11
    if flags[0]:
        nb = flags[5]
        state = base_int[2]
        for i in range(nb):
            row[cols[k]] = state[i]
            row[cols[k + 1]] = state[2 * nb + i] + base_iota[i] * ag
            k += 2
    state = top_int[2]
    nt = iota_r.size
    if flags[1]:                                  # q_g back to relative to floor 2
        for i in range(nt):
            tmp[i] = state[i] - iota_r[i] * sig[_FLOOR_DISP]
        matvec(T, tmp, xt_full)
        for i in range(nt):
            tmp[i] = state[2 * nt + i] - iota_r[i] * (sig[_FLOOR_ACC] - ag)
        matvec(T, tmp, at_full)
    else:
        matvec(T, state[:nt], xt_full)
        matvec(T, state[2 * nt:3 * nt], at_full)
    for i in range(T.shape[0]):
        row[cols[k]] = xt_full[i]
        row[cols[k + 1]] = at_full[i]
        k += 2


@njit
def _dot(a, b, offset: int) -> float:
    """``a · b[offset : offset + a.size]``, summed in index order (a kernel helper)."""
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[offset + i]
    return acc
