"""A displacement partition with several actuators on one physical substructure (seed 002).

The whole structure ``M ẍ + C ẋ + K x = −M ι ü_g`` is split as in the seed's
eqs. (2)–(4): ``M = M_a + M_p`` and so on, the physical part tested in the
lab on a fixed base. The computational substructure integrates::

    M_a ẍ + C_a ẋ + K_a x = −(M_a + M_p) ι ü_g − F_M

where ``F_M`` are the forces measured by the actuators' load cells on the
interface DOFs: the physical substructure's restoring, damping and inertia
forces (``M_p ẍ + C_p ẋ + K_p x``) including those of any device in it. The
ground acceleration acts on the *total* mass because the physical specimen
does not feel it (no shake table). Every step the integrator predicts the
interface displacements, the actuators impose them, and the measured forces
close the step (explicit, as in the seed's RK4 state-space block).

An ideal loading system can instead measure only the specimen's restoring
and damping forces (its floors are then kinematically driven); the
partition then carries the interface inertia ``M_p`` itself (pass
``computational`` with ``M_a + M_p``): the two splittings are the same whole
structure.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.integrators import Integrator, integrator_commit, integrator_predict
from vlab.hybrid.structure import LinearStructure
from vlab.jit import njit
from vlab.record import WritesColumns

__all__ = ["MultiActuatorPartition", "multi_partition_propose", "multi_partition_commit",
           "multi_partition_record"]


@njit
def multi_partition_propose(partition, targets) -> None:
    """:meth:`MultiActuatorPartition.propose` as a kernel: the interface displacements.

    Parameters
    ----------
    partition : tuple
        :attr:`MultiActuatorPartition.kernel`.
    targets : ndarray
        Filled, one per channel, m.
    """
    integ, iface, x_pred = partition[0], partition[1], partition[9]
    integrator_predict(integ)
    for k in range(iface.size):
        targets[k] = x_pred[iface[k]]


@njit
def multi_partition_commit(partition, n: int, interface) -> None:
    """:meth:`MultiActuatorPartition.commit` as a kernel: the load, then the integrator's commit.

    Parameters
    ----------
    partition : tuple
        :attr:`MultiActuatorPartition.kernel`.
    n : int
        The step.
    interface : ndarray
        Measured forces on the interface DOFs, N.
    """
    integ, iface, minus_gm, ground, load, interface_force = partition[:6]
    ug = ground[n + 1]
    for i in range(load.size):
        load[i] = minus_gm[i] * ug
    for k in range(iface.size):
        interface_force[k] = interface[k]
        load[iface[k]] -= interface[k]
    integrator_commit(integ, load)


@njit
def multi_partition_record(partition, cols, n: int, row) -> None:
    """:meth:`MultiActuatorPartition.record` as a kernel.

    Parameters
    ----------
    partition : tuple
        :attr:`MultiActuatorPartition.kernel`.
    cols : ndarray of int
        The record columns of :meth:`MultiActuatorPartition.columns`.
    n : int
        The step.
    row : ndarray
        The record row of step ``n``.
    """
    ground, interface_force, x, v, a = (partition[3], partition[5], partition[6], partition[7],
                                        partition[8])
    row[cols[0]] = ground[n + 1]
    j = 1
    for i in range(x.size):
        row[cols[j]] = x[i]
        row[cols[j + 1]] = v[i]
        row[cols[j + 2]] = a[i]
        j += 3
    for k in range(interface_force.size):
        row[cols[j + k]] = interface_force[k]


class MultiActuatorPartition(WritesColumns):
    """Computed structure, several displacement-controlled actuators, measured forces back.

    Parameters
    ----------
    computational : LinearStructure
        The computational substructure over the DOFs of the whole structure's
        floors (``M`` the computed mass on each).
    integrator : vlab.hybrid.integrators.Integrator
        Integrator of ``computational`` at the loop step.
    interface_dofs : sequence of int
        DOF of ``computational`` driven by each actuator channel.
    channels : sequence of str
        Channel names, one per interface DOF (``act1`` …).
    ground_mass : ndarray, shape (n,)
        ``(M_a + M_p) ι``: the mass on which the ground acceleration acts, kg.
    ground_acc : ndarray
        Ground acceleration at every loop step, m/s² (``ground_acc[n]`` at
        ``t = n·Δt``; one more sample than steps).
    floor_names : sequence of str, optional
        Names of the DOFs in the record (default ``floor1`` …).
    """

    def __init__(self, computational: LinearStructure, integrator, interface_dofs: Sequence[int],
                 channels: Sequence[str], ground_mass: np.ndarray, ground_acc: np.ndarray,
                 floor_names: Sequence[str] | None = None) -> None:
        n = computational.n_dof
        self.structure = computational
        self.integrator = integrator
        self.iface = np.asarray(interface_dofs, int)
        if len(channels) != self.iface.size:
            raise InputError(f"one channel name per interface DOF: {len(channels)} names for "
                             f"{self.iface.size} DOFs")
        if np.any(self.iface < 0) or np.any(self.iface >= n):
            raise InputError(f"interface DOFs {self.iface.tolist()} outside 0..{n - 1}")
        self.channels = tuple(channels)
        gm = np.asarray(ground_mass, float).reshape(-1)
        if gm.shape != (n,):
            raise InputError(f"ground_mass must have {n} entries, found {gm.shape}")
        self._minus_gm = -gm
        self.names = tuple(floor_names) if floor_names is not None else tuple(
            f"floor{i + 1}" for i in range(n))
        self._load = np.zeros(n)
        self.interface_force = np.zeros(self.iface.size)
        self.integrator.reset()
        integ = self.integrator
        if not isinstance(integ, Integrator):
            raise InputError(f"integrator {integ!r}: expected one of vlab.hybrid.integrators")
        self.ground_acc = np.ascontiguousarray(ground_acc, dtype=float)
        #: what :func:`multi_partition_propose`, :func:`multi_partition_commit` and
        #: :func:`multi_partition_record` take
        self.kernel = (integ.kernel, self.iface.astype(np.int64), self._minus_gm, self.ground_acc,
                       self._load, self.interface_force, integ.x, integ.v, integ.a, integ.x_pred)

    def columns(self) -> list[str]:
        """Record columns written by the partition."""
        cols = ["ground_acc"]
        for nm in self.names:
            cols += [f"comp.{nm}.disp", f"comp.{nm}.vel", f"comp.{nm}.rel_acc"]
        cols += [f"{ch}.interface_force" for ch in self.channels]
        return cols

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Interface displacements at the end of step ``n`` from the explicit prediction."""
        multi_partition_propose(self.kernel, targets)

    def commit(self, n: int, interface: np.ndarray) -> None:
        """``interface``: the measured forces on the interface DOFs (N); finish the step."""
        multi_partition_commit(self.kernel, n, interface)

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, computed floors, interface forces."""
        multi_partition_record(self.kernel, self._record_columns, n, row)
