"""Displacement-based partition of one DOF reproduced by a shake table (seed 003).

The computational substructure is a linear structure standing on the ground;
one of its DOFs (the *interface DOF*, e.g. the top of a support structure)
carries a physical specimen. A shake table under the specimen is commanded to
the interface DOF's **absolute** displacement ``x_g(t) + u_i(t)``, and the
force the specimen exerts on the interface DOF, measured by a load cell at its
base, is fed back to the computational side:

    M ü + C u̇ + K u = −M ι ü_g(t) + e_i f(t)

(LABS.md, berkeley-insulator: ``m ü + c u̇ + k u − f = −m ü_g``). ``f``
includes the specimen's inertial and damping forces, so the specimen's mass
is *not* part of ``M``.

Per loop step ``n → n+1`` (explicit integrator, no iteration):

1. :meth:`DisplacementPartition.propose` predicts ``u(t_{n+1})`` and asks the
   table for ``x_g(t_{n+1}) + u_i(t_{n+1})``;
2. the loading system moves the table and reads the load cell;
3. :meth:`DisplacementPartition.commit` builds the load with the measured
   force at ``t_{n+1}`` and finishes the step.

The ground part of the table target is a drift-free displacement
(:func:`vlab.loading.table.displacement_reference`, a zero-phase high-pass of
the double integral of ``ü_g``), so the table stays inside its stroke; the
computational side is driven by ``ü_g`` itself.
"""

from __future__ import annotations

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.integrators import integrator_commit, integrator_predict
from vlab.hybrid.structure import LinearStructure
from vlab.jit import njit
from vlab.loading.table import displacement_reference
from vlab.record import WritesColumns

__all__ = ["DisplacementPartition", "displacement_propose", "displacement_commit",
           "displacement_record", "displacement_interface_acceleration"]


class DisplacementPartition(WritesColumns):
    """A computed structure whose interface DOF is reproduced by a table under a specimen.

    Parameters
    ----------
    structure : LinearStructure
        The computational substructure (kg, N·s/m, N/m), displacements
        relative to the ground, influence vector ``ι``.
    integrator : vlab.hybrid.integrators.Integrator
        Explicit integrator of ``structure`` at the loop step (``predict`` /
        ``commit``).
    ground_acc : ndarray
        Ground acceleration at every loop step, m/s² (``ground_acc[n]`` at
        ``t = n·Δt``; one more sample than steps).
    dt : float
        Loop step, s.
    interface_dof : int or str, optional
        The DOF the table reproduces (index or name in ``structure``).
    highpass_hz : float, optional
        Corner of the high-pass of the table's ground displacement, Hz.
    channel : str, optional
        Name of the table channel (the loading channel of the target).

    Attributes
    ----------
    channels : tuple of str
        ``(channel,)``.
    target_disp, target_vel, target_acc : float
        The last table target (m) with its velocity (m/s) and acceleration
        (m/s², relative part extrapolated) at the end of the step, for a
        controller's reference generator.
    force : float
        The last measured interface force, N.
    """

    def __init__(self, structure: LinearStructure, integrator, ground_acc: np.ndarray, dt: float,
                 interface_dof=0, highpass_hz: float = 0.1, channel: str = "table"):
        if not isinstance(structure, LinearStructure):
            raise InputError(f"structure must be a LinearStructure, found {type(structure).__name__}")
        self.structure = structure
        self.integrator = integrator
        self.i = structure.dof_index(interface_dof)
        self.dof_name = structure.dof_names[self.i]
        self.channels = (str(channel),)
        ag = np.asarray(ground_acc, float)
        if ag.ndim != 1 or ag.size < 2 or not np.all(np.isfinite(ag)):
            raise InputError(f"ground_acc must be a finite 1-D array of ≥ 2 samples (m/s²), found "
                             f"shape {ag.shape}")
        self.ground_acc = ag
        self.dt = float(dt)
        self.ground_disp, self.ground_vel, self.ground_acc_table = displacement_reference(
            ag, self.dt, highpass_hz)
        self._minus_m_iota = np.ascontiguousarray(-(structure.M @ structure.iota), float)
        self._load = np.zeros(structure.n_dof)
        # [target_disp, target_vel, target_acc, force, a_{n-1} of the interface DOF]
        self._sig = np.zeros(5)
        self._acc = np.zeros(2)
        self._cols: list[int] = []
        self.integrator.reset()
        #: what :func:`displacement_propose`, :func:`displacement_commit` and
        #: :func:`displacement_record` take
        self.kernel = (integrator.kernel, self.ground_disp, self.ground_vel,
                       self.ground_acc_table, self.ground_acc, self._minus_m_iota, self._load,
                       self._sig, self.i)

    @property
    def target_disp(self) -> float:
        """The last table target, m."""
        return float(self._sig[0])

    @property
    def target_vel(self) -> float:
        """Velocity of the last table target, m/s."""
        return float(self._sig[1])

    @property
    def target_acc(self) -> float:
        """Acceleration of the last table target (relative part extrapolated), m/s²."""
        return float(self._sig[2])

    @property
    def force(self) -> float:
        """The last measured interface force, N."""
        return float(self._sig[3])

    # ------------------------------------------------------------------ protocol
    def columns(self) -> list[str]:
        """Record columns this partition writes."""
        d = self.dof_name
        return ["ground_acc", f"comp.{d}.rel_disp", f"comp.{d}.rel_vel", f"comp.{d}.rel_acc",
                f"comp.{d}.abs_acc", "interface.force", "interface.target_vel",
                "interface.target_acc"]

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Table target ``x_g(t_{n+1}) + u_i(t_{n+1})`` from the predicted state.

        Parameters
        ----------
        n : int
            Step index (``n → n+1``).
        targets : ndarray
            Filled with the table's displacement target, m.
        """
        displacement_propose(self.kernel, n, targets)

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Finish the step with the measured interface force.

        Parameters
        ----------
        n : int
            Step index.
        interface : ndarray
            ``interface[0]``: the force of the specimen on the interface DOF
            at ``t_{n+1}``, N (positive along the DOF).
        """
        displacement_commit(self.kernel, n, interface)

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, interface DOF state, measured force, table reference.

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of the step.
        """
        c, integ, i = self._cols, self.integrator, self.i
        ag = self.ground_acc[n + 1]
        a = integ.a[i]
        row[c[0]] = ag
        row[c[1]] = integ.x[i]
        row[c[2]] = integ.v[i]
        row[c[3]] = a
        row[c[4]] = a + ag
        row[c[5]] = self._sig[3]
        row[c[6]] = self._sig[1]
        row[c[7]] = self._sig[2]

    # ------------------------------------------------------------------ ideal table
    def interface_acceleration(self, n: int) -> tuple[float, float]:
        """Absolute acceleration of the interface DOF over step ``n → n+1``, m/s².

        What an ideal table reproduces while the step runs: the ground
        acceleration (piecewise linear: its exact mean over the step) plus the
        relative acceleration, committed at ``t_n`` and extrapolated linearly
        to ``t_{n+1}`` (``2a_n − a_{n−1}``, second order; the value at
        ``t_{n+1}`` is not known before the force is measured).

        Parameters
        ----------
        n : int
            The step being run (after :meth:`propose`).

        Returns
        -------
        (mean, end) : tuple of float
            Mean over the step and value at ``t_{n+1}``.
        """
        out = self._acc
        displacement_interface_acceleration(self.kernel, n, out)
        return float(out[0]), float(out[1])

    @staticmethod
    def explicit_mass_ratio_limit() -> float:
        """Largest specimen-to-interface mass ratio an ideal table's extrapolation keeps stable.

        The extrapolated acceleration enters the measured force through the
        specimen's mass ``μ·m``: ``a_{n+1} = −μ(2a_n − a_{n−1}) + …``, whose
        roots stay inside the unit circle for ``μ < 1/3``.
        """
        return 1.0 / 3.0

    def summary(self) -> dict:
        """Figures of the partition for a report."""
        s = self.structure
        return {"interface_dof": self.dof_name, "n_dof": s.n_dof,
                "integrator": getattr(self.integrator, "name", "")}


@njit
def displacement_propose(partition, n: int, targets) -> None:
    """:meth:`DisplacementPartition.propose` (a kernel): predict, then the table target.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementPartition.kernel`.
    n : int
        Step index (``n → n+1``).
    targets : ndarray
        ``targets[0]``: the table's displacement target, m.
    """
    integ, g_disp, g_vel, g_acc_table, _ag, _mi, load, sig, i = partition
    integrator_predict(integ)
    s, pred, nd = integ[3], integ[4], load.size
    a_n = s[2 * nd + i]
    a_hat = 2.0 * a_n - sig[4] if n > 0 else a_n
    sig[0] = g_disp[n + 1] + pred[i]
    sig[1] = g_vel[n + 1] + pred[nd + i]
    sig[2] = g_acc_table[n + 1] + a_hat
    targets[0] = sig[0]


@njit
def displacement_commit(partition, n: int, interface) -> None:
    """:meth:`DisplacementPartition.commit` (a kernel): the load with the measured force, commit.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementPartition.kernel`.
    n : int
        Step index.
    interface : ndarray
        ``interface[0]``: the specimen's force on the interface DOF at ``t_{n+1}``, N.
    """
    integ, _gd, _gv, _gat, ground_acc, minus_m_iota, load, sig, i = partition
    f = interface[0]
    sig[3] = f
    ag = ground_acc[n + 1]
    for j in range(load.size):
        load[j] = minus_m_iota[j] * ag
    load[i] += f
    sig[4] = integ[3][2 * load.size + i]
    integrator_commit(integ, load)


@njit
def displacement_record(partition, cols, n: int, row) -> None:
    """:meth:`DisplacementPartition.record` (a kernel) into the record row of step ``n``.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementPartition.kernel`.
    cols : ndarray of int
        The record columns of :meth:`DisplacementPartition.columns`.
    n : int
        Step index.
    row : ndarray
        The record's row of the step.
    """
    integ, _gd, _gv, _gat, ground_acc, _mi, load, sig, i = partition
    s, nd = integ[3], load.size
    ag = ground_acc[n + 1]
    a = s[2 * nd + i]
    row[cols[0]] = ag
    row[cols[1]] = s[i]
    row[cols[2]] = s[nd + i]
    row[cols[3]] = a
    row[cols[4]] = a + ag
    row[cols[5]] = sig[3]
    row[cols[6]] = sig[1]
    row[cols[7]] = sig[2]


@njit
def displacement_interface_acceleration(partition, n: int, out) -> None:
    """:meth:`DisplacementPartition.interface_acceleration` (a kernel): ``out = [mean, end]``.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementPartition.kernel`.
    n : int
        The step being run (after :func:`displacement_propose`).
    out : ndarray, shape (2,)
        Filled with the mean over the step and the value at ``t_{n+1}``, m/s².
    """
    integ, _gd, _gv, _gat, ground_acc, _mi, load, sig, i = partition
    a_n = integ[3][2 * load.size + i]
    a_hat = 2.0 * a_n - sig[4] if n > 0 else a_n
    ag0, ag1 = ground_acc[n], ground_acc[n + 1]
    out[0] = 0.5 * (ag0 + ag1) + 0.5 * (a_n + a_hat)
    out[1] = ag1 + a_hat
