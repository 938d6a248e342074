"""Partitions: how the computational substructure meets the loading channels.

:class:`ForceBasedPartition` is the substructure shake-table test of seed 001
(LABS.md, jhu-4story): the lower storeys are physical on a shake table, the
upper storeys are computed. Compatibility:

1. the table reproduces the ground acceleration, ``ü_g,e = ü_g``;
2. a force actuator applies the restoring force of the first computational
   storey to the interface floor, ``f_e = R_c,1 = k_c1·x_c1 + c_c1·ẋ_c1``;
3. the computational substructure is driven at its base by the measured
   absolute acceleration of the interface floor, ``ü_g,c``.
"""

from __future__ import annotations

import numpy as np

from vlab.hybrid.integrators import integrator_commit, integrator_predict
from vlab.hybrid.structure import LinearStructure
from vlab.jit import njit
from vlab.record import WritesColumns


class ForceBasedPartition(WritesColumns):
    """Physical lower storeys on a table, computed upper storeys, a force at the interface.

    Parameters
    ----------
    computational : LinearStructure
        The upper storeys, displacements relative to the interface floor.
    integrator : vlab.hybrid.integrators.Integrator
        Integrator of ``computational`` at the loop step.
    interface_stiffness, interface_damping : float
        Spring (N/m) and dashpot (N·s/m) of the first computational storey,
        whose force acts on the interface floor.
    ground_acc : ndarray
        Target ground acceleration at every loop step, m/s² (``ground_acc[n]``
        at ``t = n·Δt``; one more sample than steps).
    n_physical_floors : int
        Floors of the physical half below the interface (their outputs are
        recorded by the loading system).
    """

    channels = ("table", "force")

    def __init__(self, computational: LinearStructure, integrator, interface_stiffness: float,
                 interface_damping: float, ground_acc: np.ndarray, n_physical_floors: int = 1):
        self.structure = computational
        self.integrator = integrator
        self.k = float(interface_stiffness)
        self.c = float(interface_damping)
        self.ground_acc = ground_acc
        self._minus_m_iota = -(computational.M @ computational.iota)
        self._load = np.zeros(len(computational.iota))
        self.n_phys = n_physical_floors
        self.signals = np.zeros(2)       # base acceleration (m/s²), force target (N)
        self.integrator.reset()
        self._cols: list[int] = []
        #: what the kernels below take
        self.kernel = (integrator.kernel, np.array([self.k, self.c]), self._minus_m_iota,
                       self._load, ground_acc, self.signals, integrator.x, integrator.a)

    base_acc = property(lambda self: float(self.signals[0]),
                        doc="Measured absolute acceleration of the interface floor, m/s².")
    force_target = property(lambda self: float(self.signals[1]), doc="Interface force target, N.")

    def columns(self) -> list[str]:
        """Record columns this partition writes."""
        cols = ["ground_acc", "interface.base_acc"]
        for i in range(len(self.structure.iota)):
            f = self.n_phys + 1 + i
            cols += [f"comp.floor{f}.rel_disp", f"comp.floor{f}.rel_acc"]
        return cols

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Table target ``ü_g(t)``; force target ``R_c,1`` at ``t`` from the predicted state."""
        self.integrator.predict()
        force_targets(self.kernel, n, targets)

    def commit(self, n: int, interface: np.ndarray) -> None:
        """``interface[0]`` is the measured absolute acceleration of the interface floor."""
        base_load(self.kernel, interface)
        self.integrator.commit(self._load)

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, base input of the computed part, its floors."""
        force_partition_record(self.kernel, self._record_columns, n, row)


@njit
def force_targets(partition, n: int, targets) -> None:
    """Table target ``ü_g(t)`` and force target ``R_c,1`` from the integrator's prediction.

    Parameters
    ----------
    partition : tuple
        :attr:`ForceBasedPartition.kernel` (its integrator has predicted step ``n``).
    n : int
    targets : ndarray
        Filled: [table acceleration m/s², force N].
    """
    integ, kc, _m_iota, _load, ground, sig, _x, _a = partition
    pred = integ[4]
    nd = pred.size // 2
    sig[1] = kc[0] * pred[0] + kc[1] * pred[nd]
    targets[0] = ground[n + 1]
    targets[1] = sig[1]


@njit
def base_load(partition, interface) -> None:
    """The load ``−M ι ü_g,c`` of the measured interface acceleration ``interface[0]`` (m/s²)."""
    _integ, _kc, m_iota, load, _ground, sig, _x, _a = partition
    a = interface[0]
    sig[0] = a
    for i in range(load.size):
        load[i] = m_iota[i] * a


@njit
def force_partition_step(partition, n: int, targets) -> None:
    """:meth:`ForceBasedPartition.propose` in compiled code."""
    integrator_predict(partition[0])
    force_targets(partition, n, targets)


@njit
def force_partition_commit(partition, interface) -> None:
    """:meth:`ForceBasedPartition.commit` in compiled code."""
    base_load(partition, interface)
    integrator_commit(partition[0], partition[3])


@njit
def force_partition_record(partition, cols, n: int, row) -> None:
    """:meth:`ForceBasedPartition.record` in compiled code.

    Parameters
    ----------
    partition : tuple
        :attr:`ForceBasedPartition.kernel`.
    cols : ndarray of int
        Its record columns.
    n : int
    row : ndarray
    """
    _integ, _kc, _m_iota, _load, ground, sig, x, a = partition
    row[cols[0]] = ground[n + 1]
    row[cols[1]] = sig[0]
    for i in range(x.size):
        row[cols[2 + 2 * i]] = x[i]
        row[cols[3 + 2 * i]] = a[i]
