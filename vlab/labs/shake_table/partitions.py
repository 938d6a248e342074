"""The computational half of a shake-table lab: partitions, the whole structure, the reference.

``partition.type = "table"`` (berkeley-insulator's family):

* no ``[substructure]`` — a conventional shake-table test:
  :class:`ConventionalTablePartition` asks the table for the drift-free
  displacement of the ground motion (:func:`vlab.loading.table.displacement_reference`);
* with one — the specimen stands on DOF ``dof`` of the computed structure:
  :class:`SupportTablePartition` (a :class:`~vlab.hybrid.displacement_partition.DisplacementPartition`
  that records every computed floor) asks the table for ``x_g + u_dof`` and
  feeds the specimen's measured base force (−load cell) back.

``partition.type = "force"`` (jhu-4story's family): the storeys above are
computed, driven at their base by the measured absolute acceleration of the
top physical floor; the force actuator there applies the first computed
storey's restoring force (:class:`~vlab.hybrid.partition.ForceBasedPartition`).

The whole structure (:func:`whole_structure`) couples the computed part and
the storeys linearised from the MJCF: one structure ``b`` standing on DOF
``i`` of another ``a``, ``b``'s coordinates relative to that DOF; in
displacements relative to the ground ``X = [x_a, x_b]`` with ``y = x_b −
x_i·1`` the storeys' deformations, ``K = diag(K_a, 0) + Tᵀ K_b T`` (likewise
``C``), ``T = [−1·e_iᵀ, I]``, ``M = diag(M_a + m_r e_i e_iᵀ, M_b)`` (``m_r``:
the rigid base plate under the load cell, whose inertia the measured force
includes), ``ι = [ι_a, 1]``.

Floors are numbered from 1 at the lowest mass: ``table`` with a
substructure — the computed floors first, then the specimen's; ``force`` —
the physical floors, then the computed ones; ``table`` alone — the
specimen's. ``floorI.disp`` is relative to the ground of the whole structure:
the table for a conventional test and for ``force`` (the table *is* the
ground there), the ground under the computed support otherwise.
"""

from __future__ import annotations

import numpy as np

from vlab.hybrid.displacement_partition import DisplacementPartition
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.loading.table import displacement_reference
from vlab.record import WritesColumns

__all__ = ["ConventionalTablePartition", "SupportTablePartition", "couple", "whole_structure",
           "add_outputs", "achieved_table_acc"]


class ConventionalTablePartition(WritesColumns):
    """No computed substructure: the table reproduces the ground motion.

    Parameters
    ----------
    ground_acc : ndarray
        Target ground acceleration at every loop step, m/s² (one more sample than steps).
    dt : float
        Loop step, s.
    highpass_hz : float
        Corner of the high-pass of the table's displacement reference, Hz.

    Attributes
    ----------
    target_disp, target_vel, target_acc : float
        The last table target (m) with its velocity (m/s) and acceleration (m/s²).
    """

    channels = ("table",)

    def __init__(self, ground_acc: np.ndarray, dt: float, highpass_hz: float):
        self.ground_acc = np.asarray(ground_acc, float)
        self.ground_disp, self.ground_vel, self.ground_acc_table = displacement_reference(
            self.ground_acc, dt, highpass_hz)
        self._sig = np.zeros(3)
        self._cols: list[int] = []

    target_disp = property(lambda self: float(self._sig[0]), doc="The last table target, m.")
    target_vel = property(lambda self: float(self._sig[1]), doc="Its velocity, m/s.")
    target_acc = property(lambda self: float(self._sig[2]), doc="Its acceleration, m/s².")

    def columns(self) -> list[str]:
        """Record columns this partition writes."""
        return ["ground_acc", "interface.target_vel", "interface.target_acc"]

    def propose(self, n: int, targets: np.ndarray) -> None:
        """The table's displacement target at the end of step ``n``, m.

        Parameters
        ----------
        n : int
        targets : ndarray
        """
        s = self._sig
        s[0], s[1], s[2] = self.ground_disp[n + 1], self.ground_vel[n + 1], self.ground_acc_table[n + 1]
        targets[0] = s[0]

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Nothing is computed.

        Parameters
        ----------
        n : int
        interface : ndarray
        """

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion and the table reference's velocity and acceleration.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, s = self._cols, self._sig
        row[c[0]], row[c[1]], row[c[2]] = self.ground_acc[n + 1], s[1], s[2]

    def interface_acceleration(self, n: int) -> tuple[float, float]:
        """The ground acceleration's mean over step ``n`` and its end value, m/s² (ideal table).

        Parameters
        ----------
        n : int
        """
        a0, a1 = self.ground_acc[n], self.ground_acc[n + 1]
        return 0.5 * (a0 + a1), float(a1)


class SupportTablePartition(DisplacementPartition):
    """:class:`DisplacementPartition` that also records every computed floor.

    Parameters
    ----------
    *args, **kwargs
        As :class:`~vlab.hybrid.displacement_partition.DisplacementPartition`.
    """

    def columns(self) -> list[str]:
        """Record columns: the parent's, then ``sub.floorI.rel_disp`` and ``.rel_acc``."""
        n = self.structure.n_dof
        return super().columns() + [f"sub.floor{i + 1}.{q}" for i in range(n)
                                    for q in ("rel_disp", "rel_acc")]

    def bind(self, record) -> None:
        """Look the columns up once (the parent's first eight, then the floors').

        Parameters
        ----------
        record : Record
        """
        super().bind(record)
        self._floor_cols = self._cols[8:]

    def record(self, n: int, row: np.ndarray) -> None:
        """The parent's record, then every computed floor's displacement and acceleration.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        super().record(n, row)
        x, a, c = self.integrator.x, self.integrator.a, self._floor_cols
        for i in range(x.size):
            row[c[2 * i]] = x[i]
            row[c[2 * i + 1]] = a[i]


def couple(a: LinearStructure, i: int, Mb: np.ndarray, Cb: np.ndarray, Kb: np.ndarray,
           rigid_mass: float = 0.0) -> LinearStructure:
    """Structure ``b`` (coordinates relative to DOF ``i`` of ``a``) standing on ``a``.

    See the module docstring: ``K = diag(K_a, 0) + Tᵀ K_b T``, ``T = [−1·e_iᵀ, I]``.

    Parameters
    ----------
    a : LinearStructure
        The lower structure (relative to the ground, influence ``ι_a``).
    i : int
        Its DOF that carries ``b``.
    Mb, Cb, Kb : ndarray
        ``b``'s matrices (kg, N·s/m, N/m) in displacements relative to DOF ``i``;
        its rigid-body mode is all ones.
    rigid_mass : float
        Mass rigidly on DOF ``i`` with ``b`` (kg).

    Returns
    -------
    LinearStructure
        In displacements relative to the ground, ``a``'s DOFs first.
    """
    na, nb = a.n_dof, Mb.shape[0]
    T = np.zeros((nb, na + nb))
    T[:, i] = -1.0
    T[:, na:] = np.eye(nb)
    M = np.zeros((na + nb, na + nb))
    M[:na, :na] = a.M
    M[i, i] += rigid_mass
    M[na:, na:] = Mb
    C = np.zeros_like(M)
    K = np.zeros_like(M)
    C[:na, :na], K[:na, :na] = a.C, a.K
    C += T.T @ Cb @ T
    K += T.T @ Kb @ T
    iota = np.concatenate([np.asarray(a.iota, float), np.ones(nb)])
    return LinearStructure(M, C, K, iota)


def whole_structure(cfg, specimen_mck, rigid_base: float) -> LinearStructure:
    """The whole structure of a lab (module docstring), floors numbered as the outputs.

    Parameters
    ----------
    cfg : ShakeTableConfig
    specimen_mck : tuple of ndarray
        The storeys' M, C, K relative to the table (:func:`.specimen.linear_specimen`).
    rigid_base : float
        Mass under the specimen's load cell, kg (the support carries it).
    """
    Ms, Cs, Ks = specimen_mck
    sub = cfg.substructure
    if sub is None:
        return LinearStructure(Ms, Cs, Ks, np.ones(len(Ms)))
    if cfg.partition == "table":
        return couple(sub, cfg.dof, Ms, Cs, Ks, rigid_base)
    specimen = LinearStructure(Ms, Cs, Ks, np.ones(len(Ms)))
    return couple(specimen, len(Ms) - 1, sub.M, sub.C, sub.K)


def achieved_table_acc(record, dt: float) -> np.ndarray:
    """The acceleration the table produced, m/s², at t = 0 … the last step (from rest).

    Realistic: central differences of the table's velocity (MuJoCo's, column
    ``table.velocity``), ``(v_{k+1} − v_{k−1})/2Δt``. The instantaneous
    acceleration sampled every step (``table.acc_true``) aliases the oil
    column's motion within the step (the valve's flow is held over it): as
    the reference's input it leaves about 1 % of error on the frame example,
    the velocity increments 0.1 %. Ideal: the imposed acceleration.

    Parameters
    ----------
    record : Record
    dt : float
        Loop step, s.
    """
    if "table.velocity" not in record.columns:
        return np.concatenate([[0.0], record["table.acc_true"]])
    v = np.concatenate([[0.0], record["table.velocity"]])
    a = np.zeros_like(v)
    a[1:-1] = (v[2:] - v[:-2]) / (2 * dt)
    a[-1] = (v[-1] - v[-2]) / dt
    return a


def add_outputs(cfg, whole: LinearStructure, record, ground_acc: np.ndarray, dt: float) -> None:
    """``hybrid.floorI.*``, ``reference.floorI.*`` and ``reference_target.floorI.*``.

    Hybrid: the specimen's floors from its joints (displacement) and
    accelerometers (absolute acceleration), the computed ones from the
    integrator (``force``: relative to the top physical floor, plus its
    displacement and measured acceleration). ``reference``: the whole
    structure on the table acceleration the table produced
    (:func:`achieved_table_acc`) — except with a computed support, where the table reproduces the
    support's top and ``reference`` is on the target motion, like
    ``reference_target``.

    Parameters
    ----------
    cfg : ShakeTableConfig
    whole : LinearStructure
    record : Record
    ground_acc : ndarray
        Target ground acceleration, samples at t = 0 … the last step.
    dt : float
        Loop step, s.
    """
    p_n = len(cfg.joints)
    sub = cfg.substructure
    phys = [(f"spec.floor{j + 1}.disp", f"spec.floor{j + 1}.acc") for j in range(p_n)]
    out = []                                 # (disp, abs_acc) per floor of the whole structure
    if sub is None:
        out = [(record[d], record[a]) for d, a in phys]
    elif cfg.partition == "table":
        a_g = record["ground_acc"]
        u_i = record[f"sub.floor{cfg.dof + 1}.rel_disp"]
        out = [(record[f"sub.floor{i + 1}.rel_disp"],
                record[f"sub.floor{i + 1}.rel_acc"] + sub.iota[i] * a_g) for i in range(sub.n_dof)]
        out += [(u_i + record[d], record[a]) for d, a in phys]
    else:
        out = [(record[d], record[a]) for d, a in phys]
        d_top, a_base = record[phys[-1][0]], record["interface.base_acc"]
        for i in range(sub.n_dof):
            f = p_n + 1 + i
            out.append((d_top + record[f"comp.floor{f}.rel_disp"],
                        a_base + record[f"comp.floor{f}.rel_acc"]))
    for i, (d, a) in enumerate(out):
        record.add(f"hybrid.floor{i + 1}.disp", d)
        record.add(f"hybrid.floor{i + 1}.abs_acc", a)
    achieved = ground_acc
    if (sub is None or cfg.partition == "force") and cfg.achieved == "sampled":
        achieved = np.concatenate([[0.0], record["table.acc_true"]])   # [table] achieved
    elif sub is None or cfg.partition == "force":
        achieved = achieved_table_acc(record, dt)
    for prefix, acc in (("reference", achieved), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(whole.n_dof):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])
