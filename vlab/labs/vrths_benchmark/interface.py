"""vrths-benchmark as an experimental site: what ``vlab serve`` exposes to an OpenSees client."""

from __future__ import annotations

import numpy as np

from vlab.serve.interface import SiteInterface

__all__ = ["site_interface"]


def site_interface(lab, p) -> SiteInterface:
    """vrths-benchmark's interface for ``vlab serve``: the frame's DOF 1 and the nominal specimen."""
    from .parameters import DOF
    from .plant import nominal_plant
    from .structure import numerical_structure
    num = numerical_structure(p, lab)
    nom = nominal_plant(p, lab)
    one = np.ones((1, 1))
    return SiteInterface(
        dofs=(num.dof_names[DOF],), substructure_dofs=tuple(num.dof_names),
        interface_index=(DOF,), M=np.array(num.M), C=np.array(num.C), K=np.array(num.K),
        iota=np.array(num.iota, float), specimen_mass=nom.m_e * one,
        specimen_damping=nom.c_e * one, specimen_stiffness=nom.k_e * one,
        ideal_inertia=np.zeros((1, 1)), stiffness_source="nominal specimen (k_e)")
