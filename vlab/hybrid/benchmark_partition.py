"""Displacement partition: an MDOF numerical substructure with one physical DOF.

The vRTHS benchmark's partition (Silva et al. 2020; LABS.md, vrths-benchmark):
the whole structure ``M ẍ + C ẋ + K x = −M ι ü_g`` is split at one DOF ``i``
into a physical specimen ``(m_e, c_e, k_e)`` and the numerical remainder
``M_N = M − M_E``, ``C_N = C − C_E``, ``K_N = K − K_E`` (``M_E`` etc. zero but
for entry ``(i, i)``). The numerical part obeys

    M_N ẍ + C_N ẋ + K_N x = −M ι ü_g − e_i F_exp,

``F_exp`` being the force measured on the specimen while the actuator imposes
the numerical displacement ``x_i`` on it. The ground motion loads the
numerical side with the *whole* mass (the specimen sits on a fixed reaction,
it is not base-excited); the specimen's own inertia reaches the numerical
side through ``F_exp``.

:class:`DisplacementInterfacePartition` also keeps two energies of the
hybrid structure for the loading system's instability monitor: the energy
the ground motion has put in, ``E_in = −∫ ẋᵀ M ι ü_g dt``, and the energy
its damping has dissipated, ``E_d = ∫ ẋᵀ C_d ẋ dt`` (``C_d`` the damping of
the whole structure, numerical plus the specimen's nominal dashpot, on the
numerical velocities).
"""

from __future__ import annotations

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.structure import LinearStructure
from vlab.record import WritesColumns

__all__ = ["split_at_dof", "DisplacementInterfacePartition"]


def split_at_dof(whole: LinearStructure, dof: int, m_e: float, c_e: float,
                 k_e: float) -> LinearStructure:
    """The numerical substructure left when a specimen is taken out at one DOF.

    Parameters
    ----------
    whole : LinearStructure
        The reference structure (kg, N·s/m, N/m).
    dof : int
        Interface DOF, 0-based.
    m_e, c_e, k_e : float
        Specimen mass (kg), damping (N·s/m) and stiffness (N/m).

    Returns
    -------
    LinearStructure
        ``M_N, C_N, K_N`` with the specimen's values subtracted at ``(dof, dof)``;
        same ``iota`` and DOF names.

    Raises
    ------
    InputError
        When ``dof`` is out of range or the remainder is not a valid structure
        (e.g. a specimen heavier or stiffer than the DOF it replaces).
    """
    n = whole.n_dof
    if not 0 <= int(dof) < n:
        raise InputError(f"interface dof {dof}; expected 0..{n - 1}")
    M, C, K = (np.array(a, dtype=float) for a in (whole.M, whole.C, whole.K))
    M[dof, dof] -= m_e
    C[dof, dof] -= c_e
    K[dof, dof] -= k_e
    return LinearStructure(M, C, K, whole.iota, whole.dof_names)


class DisplacementInterfacePartition(WritesColumns):
    """Numerical MDOF substructure imposing one DOF's displacement on a specimen.

    Channel ``channel`` (one loading channel) gets the predicted displacement
    of DOF ``dof`` as its target; the interface measurement returned by the
    loading system is the specimen force ``F_exp`` (N), which enters the
    numerical equation with a minus sign at that DOF.

    Parameters
    ----------
    numerical : LinearStructure
        ``M_N, C_N, K_N`` (see :func:`split_at_dof`).
    ground_mass : ndarray, shape (n,)
        ``M ι`` of the *whole* structure, kg: the ground motion's load is
        ``−M ι ü_g``.
    integrator : vlab.hybrid.integrators.Integrator
        Integrator of ``numerical`` at the loop step.
    ground_acc : ndarray
        Ground acceleration at every loop step, m/s² (``ground_acc[n]`` at
        ``t = n·Δt``; one more sample than steps).
    dof : int
        Interface DOF, 0-based.
    channel : str
        Name of the loading channel (``actuator``).
    dissipation : ndarray, shape (n, n), optional
        Damping matrix ``C_d`` of the energy bookkeeping, N·s/m (default
        ``C_N``).

    Attributes
    ----------
    energy_input : float
        ``−∫ ẋᵀ M ι ü_g dt`` so far, J (trapezoidal in time, over the committed
        displacement increments).
    energy_dissipated : float
        ``∫ ẋᵀ C_d ẋ dt`` so far, J (trapezoidal, committed velocities).
    """

    def __init__(self, numerical: LinearStructure, ground_mass: np.ndarray, integrator,
                 ground_acc: np.ndarray, dof: int = 0, channel: str = "actuator",
                 dissipation: np.ndarray | None = None):
        n = numerical.n_dof
        if not 0 <= int(dof) < n:
            raise InputError(f"interface dof {dof}; expected 0..{n - 1}")
        self.structure = numerical
        self.channels = (channel,)
        self.integrator = integrator
        self.ground_acc = ground_acc
        self.dof = int(dof)
        self._mi = np.asarray(ground_mass, dtype=float).reshape(n)
        self._mi_list = [float(v) for v in self._mi]
        self._load = np.zeros(n)
        self._x_prev = [0.0] * n
        self._half_dt = 0.5 * float(integrator.dt)
        cd = numerical.C if dissipation is None else np.asarray(dissipation, dtype=float)
        if cd.shape != (n, n):
            raise InputError(f"dissipation matrix has shape {cd.shape}; expected ({n}, {n})")
        self._cd = [[float(v) for v in row] for row in cd]
        self.energy_input = 0.0
        self.energy_dissipated = 0.0
        self._power_d = 0.0
        self.force = 0.0
        self.integrator.reset()
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns this partition writes.

        ``comp.floor{i}.rel_disp`` / ``rel_acc``: displacement and acceleration
        of every numerical DOF relative to the ground (the recording draws
        them as a stick model standing on the ground).
        """
        cols = ["ground_acc", "interface.force", "interface.energy_input",
                "interface.energy_dissipated"]
        for i in range(self.structure.n_dof):
            cols += [f"comp.floor{i + 1}.rel_disp", f"comp.floor{i + 1}.rel_acc"]
        return cols

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Target of the channel: the predicted displacement of the interface DOF at ``t_{n+1}``.

        Parameters
        ----------
        n : int
            Step (0-based).
        targets : ndarray, shape (1,)
            Filled with the target displacement, m.
        """
        x = self.integrator.predict()
        targets[0] = x[self.dof]

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Finish the step with the measured specimen force.

        Parameters
        ----------
        n : int
            Step (0-based).
        interface : ndarray, shape (1,)
            ``interface[0]``: the specimen force at ``t_{n+1}``, N.
        """
        f = float(interface[0])
        self.force = f
        ag = float(self.ground_acc[n + 1])
        integ = self.integrator
        np.multiply(self._mi, -ag, out=self._load)
        self._load[self.dof] -= f
        integ.commit(self._load)
        # energy input: −Σ m_i ι_i Δx_i · (ü_g,n + ü_g,n+1)/2
        a_mid = 0.5 * (float(self.ground_acc[n]) + ag)
        x_new, x_old, mi = integ.x.tolist(), self._x_prev, self._mi_list
        e = 0.0
        for i in range(len(mi)):
            e += mi[i] * (x_new[i] - x_old[i])
        self.energy_input -= e * a_mid
        self._x_prev = x_new
        # dissipation: ∫ vᵀ C_d v dt, trapezoidal
        v, cd = integ.v.tolist(), self._cd
        pw = 0.0
        for i in range(len(cd)):
            row = cd[i]
            acc = 0.0
            for j in range(len(cd)):
                acc += row[j] * v[j]
            pw += v[i] * acc
        self.energy_dissipated += self._half_dt * (pw + self._power_d)
        self._power_d = pw

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, interface force, energies and the numerical DOFs of a step.

        Parameters
        ----------
        n : int
            Step (0-based).
        row : ndarray
            The record row of the step.
        """
        cols = self._cols
        row[cols[0]] = self.ground_acc[n + 1]
        row[cols[1]] = self.force
        row[cols[2]] = self.energy_input
        row[cols[3]] = self.energy_dissipated
        x, a = self.integrator.x, self.integrator.a
        for i in range(len(x)):
            row[cols[4 + 2 * i]] = x[i]
            row[cols[5 + 2 * i]] = a[i]
