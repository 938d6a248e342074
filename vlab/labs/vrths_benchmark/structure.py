"""The computational half of vrths-benchmark: the case's reference frame and its numerical part."""

from __future__ import annotations

import numpy as np

from vlab.hybrid.benchmark_partition import split_at_dof
from vlab.hybrid.structure import LinearStructure
from vlab.params import ParamSet

import math

from .parameters import CASES, DOF, K_REFERENCE, N_DOF, NOMINAL_SPECIMEN
from .plant import nominal_plant


def _case(p: ParamSet) -> tuple[float, float]:
    return CASES[int(p["case"])]


def whole_structure(p: ParamSet) -> LinearStructure:
    """The reference 3-DOF structure of the case (classical modal damping).

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    """
    from vlab.stability import modal_damping_matrix
    m, zeta = _case(p)
    M = m * np.eye(N_DOF)
    C = modal_damping_matrix(M, K_REFERENCE, zeta)
    C = 0.5 * (C + C.T)
    return LinearStructure(M, C, K_REFERENCE, dof_names=("floor1", "floor2", "floor3"))


def numerical_structure(p: ParamSet, lab=None) -> LinearStructure:
    """``M_N, C_N, K_N``: the case's reference structure less the benchmark's nominal specimen.

    The partition is planned with the published nominal specimen
    (:data:`~.parameters.NOMINAL_SPECIMEN`: a lab subtracts what it believes
    the specimen to be); the MJCF is the specimen built, so an edit of the
    file, or a drawn ``k_e``, changes the physical half only. For case 1 this
    is the lab file's ``[substructure]``.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    lab : DisplacementLab, optional
        Unused (the same for every lab file of this analysis).
    """
    m, k, zeta = NOMINAL_SPECIMEN
    return split_at_dof(whole_structure(p), DOF, m, 2 * zeta * math.sqrt(k * m), k)


def tested_structure(p: ParamSet, k_e: float | None = None, c_e: float | None = None,
                     m_e: float | None = None, lab=None) -> LinearStructure:
    """The structure a run actually tests: the numerical part plus the specimen built.

    ``M_N, C_N, K_N`` (planned with the nominal specimen) with the physical
    specimen's ``m_e, c_e, k_e`` added back at DOF 1 — the reference structure
    itself when the specimen is nominal.

    Parameters
    ----------
    p : ParamSet
    k_e, c_e, m_e : float, optional
        The specimen's stiffness (N/m), damping (N·s/m) and mass (kg); nominal when omitted.
    lab : DisplacementLab, optional
        Default: the preset's.
    """
    nom = nominal_plant(p, lab)
    num = numerical_structure(p, lab)
    k_e = nom.k_e if k_e is None else float(k_e)
    c_e = nom.c_e if c_e is None else float(c_e)
    m_e = nom.m_e if m_e is None else float(m_e)
    M, C, K = (np.array(a, dtype=float) for a in (num.M, num.C, num.K))
    M[DOF, DOF] += m_e
    C[DOF, DOF] += c_e
    K[DOF, DOF] += k_e
    return LinearStructure(M, C, K, num.iota, num.dof_names)
