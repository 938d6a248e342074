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
from vlab.hybrid.integrators import integrator_commit, integrator_predict
from vlab.hybrid.structure import LinearStructure
from vlab.jit import njit
from vlab.record import WritesColumns

__all__ = ["split_at_dof", "DisplacementInterfacePartition", "interface_propose", "interface_commit",
           "interface_record"]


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
        self._mi = np.ascontiguousarray(np.asarray(ground_mass, dtype=float).reshape(n))
        self._load = np.zeros(n)
        self._x_prev = np.zeros(n)
        self._half_dt = 0.5 * float(integrator.dt)
        cd = numerical.C if dissipation is None else np.asarray(dissipation, dtype=float)
        if cd.shape != (n, n):
            raise InputError(f"dissipation matrix has shape {cd.shape}; expected ({n}, {n})")
        self._cd = np.ascontiguousarray(cd, dtype=float)
        #: [energy_input J, energy_dissipated J, last dissipated power W, interface force N]
        self.energy_state = np.zeros(4)
        self.integrator.reset()
        self._cols: list[int] = []
        self._col_index = np.zeros(4 + 2 * n, dtype=np.int64)     # set by bind
        integ = self.integrator
        #: what :func:`interface_load`, :func:`interface_energies` and
        #: :func:`interface_record` take (with the integrator's kernel and views)
        self.kernel = (integ.kernel, np.ascontiguousarray(ground_acc, dtype=float), self._mi,
                       self._load, self._x_prev, self._cd, self.energy_state, self.dof,
                       self._half_dt, integ.x, integ.v, integ.a, integ.x_pred, self._col_index)

    @property
    def energy_input(self) -> float:
        """``−∫ ẋᵀ M ι ü_g dt`` so far, J."""
        return float(self.energy_state[0])

    @energy_input.setter
    def energy_input(self, value: float) -> None:
        self.energy_state[0] = value

    @property
    def energy_dissipated(self) -> float:
        """``∫ ẋᵀ C_d ẋ dt`` so far, J."""
        return float(self.energy_state[1])

    @energy_dissipated.setter
    def energy_dissipated(self, value: float) -> None:
        self.energy_state[1] = value

    @property
    def force(self) -> float:
        """The interface force of the last step, N."""
        return float(self.energy_state[3])

    def bind(self, record) -> None:
        """Look up the record's column indices once (outside the loop).

        Parameters
        ----------
        record : vlab.record.Record
        """
        super().bind(record)
        self._col_index[:] = self._cols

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
        interface_load(self.kernel, n, float(interface[0]))
        self.integrator.commit(self._load)
        interface_energies(self.kernel, n)

    def record(self, n: int, row: np.ndarray) -> None:
        """Ground motion, interface force, energies and the numerical DOFs of a step.

        Parameters
        ----------
        n : int
            Step (0-based).
        row : ndarray
            The record row of the step.
        """
        interface_record(self.kernel, n, row)


@njit
def interface_load(partition, n: int, force: float) -> None:
    """The load of step ``n``'s commit (a kernel): ``−M ι ü_g(t_{n+1}) − e_i F_exp``.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`; its load vector is filled.
    n : int
        Step (0-based).
    force : float
        The measured specimen force at ``t_{n+1}``, N.
    """
    ground_acc, mi, load, state, dof = partition[1], partition[2], partition[3], partition[6], partition[7]
    state[3] = force
    ag = ground_acc[n + 1]
    for i in range(mi.size):
        load[i] = mi[i] * -ag
    load[dof] -= force


@njit
def interface_energies(partition, n: int) -> None:
    """The energies after step ``n``'s commit (a kernel): input and dissipation, trapezoidal.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`; its energies advance.
    n : int
        Step (0-based).
    """
    (_integ, ground_acc, mi, _load, x_old, cd, state, _dof, half_dt, x, v, _a, _pred,
     _cols) = partition
    ag = ground_acc[n + 1]
    # energy input: −Σ m_i ι_i Δx_i · (ü_g,n + ü_g,n+1)/2
    a_mid = 0.5 * (ground_acc[n] + ag)
    e = 0.0
    for i in range(mi.size):
        e += mi[i] * (x[i] - x_old[i])
    state[0] -= e * a_mid
    for i in range(mi.size):     # (a loop: cheaper than a slice copy in compiled code)
        x_old[i] = x[i]
    # dissipation: ∫ vᵀ C_d v dt, trapezoidal
    pw = 0.0
    for i in range(cd.shape[0]):
        acc = 0.0
        for j in range(cd.shape[0]):
            acc += cd[i, j] * v[j]
        pw += v[i] * acc
    state[1] += half_dt * (pw + state[2])
    state[2] = pw


@njit
def interface_propose(partition, targets) -> None:
    """:meth:`DisplacementInterfacePartition.propose` in compiled steps: predict, the interface DOF.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`.
    targets : ndarray, shape (1,)
        Filled with the target displacement, m.
    """
    integrator_predict(partition[0])
    targets[0] = partition[12][partition[7]]


@njit
def interface_commit(partition, n: int, force: float) -> None:
    """:meth:`DisplacementInterfacePartition.commit` in compiled steps (after :func:`interface_propose`).

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`.
    n : int
        Step (0-based).
    force : float
        The measured specimen force at ``t_{n+1}``, N.
    """
    interface_load(partition, n, force)
    integrator_commit(partition[0], partition[3])
    interface_energies(partition, n)


@njit
def interface_record(partition, n: int, row) -> None:
    """:meth:`DisplacementInterfacePartition.record` (a kernel): the step's columns into ``row``.

    Parameters
    ----------
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`.
    n : int
        Step (0-based).
    row : ndarray
        The record row of the step.
    """
    ground_acc, state, x, a, cols = partition[1], partition[6], partition[9], partition[11], partition[13]
    row[cols[0]] = ground_acc[n + 1]
    row[cols[1]] = state[3]
    row[cols[2]] = state[0]
    row[cols[3]] = state[1]
    for i in range(x.size):
        row[cols[4 + 2 * i]] = x[i]
        row[cols[5 + 2 * i]] = a[i]
