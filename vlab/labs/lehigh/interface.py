"""The Lehigh labs as experimental sites: what ``vlab serve`` exposes to an OpenSees client."""

from __future__ import annotations

import numpy as np

from vlab.serve.interface import SiteInterface

__all__ = ["site_interface"]


def site_interface(lab, p) -> SiteInterface:
    """The Lehigh lab ``lab``'s interface for ``vlab serve``: the three DBF floors.

    The specimen stiffness is the frame and bracing with the bracing DOFs
    condensed and the dampers removed (nominal).
    """
    from vlab.labs.lehigh import N_DBF_FLOORS
    nf = lab.case.n_floors
    ma, ca, ka = lab.analytical(p)
    mp, cp, kp = lab.dbf_matrices(p)
    f = list(range(N_DBF_FLOORS))
    b = list(range(N_DBF_FLOORS, mp.shape[0]))
    k_ff, k_fb, k_bb = kp[np.ix_(f, f)], kp[np.ix_(f, b)], kp[np.ix_(b, b)]
    k_cond = k_ff - k_fb @ np.linalg.solve(k_bb, k_fb.T) if b else k_ff
    m_spec = np.diag(np.diag(mp)[f]).astype(float)
    for fl in lab.case.damper_floors:            # the bracing's mass rides on the floor
        m_spec[fl - 1, fl - 1] += p["dbf.brace_mass"]
    names = tuple(f"floor{i + 1}" for i in range(nf))
    return SiteInterface(
        dofs=names[:N_DBF_FLOORS], substructure_dofs=names, interface_index=tuple(f),
        M=np.array(ma, float), C=np.array(ca, float), K=np.array(ka, float), iota=np.ones(nf),
        specimen_mass=m_spec, specimen_damping=np.array(cp[np.ix_(f, f)]),
        specimen_stiffness=0.5 * (k_cond + k_cond.T),
        ideal_inertia=np.eye(N_DBF_FLOORS) * p["dbf.floor_mass"],
        stiffness_source="nominal frame and bracing, bracing DOFs condensed (dampers removed)",
        loading_reads_state=True,
        notes=("specimen.mass lumps each bracing's mass on the floor it rides on; the MR "
               "dampers' forces come through the measured forces only",))
