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

from vlab.hybrid.structure import LinearStructure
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
        self.base_acc = 0.0
        self.force_target = 0.0
        self.integrator.reset()
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns this partition writes."""
        cols = ["ground_acc", "interface.base_acc"]
        for i in range(len(self.structure.iota)):
            f = self.n_phys + 1 + i
            cols += [f"comp.floor{f}.rel_disp", f"comp.floor{f}.rel_acc"]
        return cols

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Table target ``ü_g(t)``; force target ``R_c,1`` at ``t`` from the predicted state."""
        x = self.integrator.predict()
        v = self.integrator.v_pred
        self.force_target = self.k * x[0] + self.c * v[0]
        targets[0] = self.ground_acc[n + 1]
        targets[1] = self.force_target

    def commit(self, n: int, interface: np.ndarray) -> None:
        """``interface[0]`` is the measured absolute acceleration of the interface floor."""
        a = float(interface[0])
        self.base_acc = a
        np.multiply(self._minus_m_iota, a, out=self._load)
        self.integrator.commit(self._load)

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, base input of the computed part, its floors."""
        cols = self._cols
        row[cols[0]] = self.ground_acc[n + 1]
        row[cols[1]] = self.base_acc
        x, a = self.integrator.x, self.integrator.a
        for i in range(len(x)):
            row[cols[2 + 2 * i]] = x[i]
            row[cols[3 + 2 * i]] = a[i]
