"""What a client needs to model the rest of a lab's structure, and what the site answers for.

A lab is servable when its partition imposes displacements on a specimen that
stands on a fixed reaction (no shake table: the genericClient protocol carries
displacements relative to the ground, not the ground motion). For such a lab
:func:`site_interface` gives

* the interface DOFs (one genericClient node each, in this order);
* the numerical substructure ``M, C, K`` over its own DOFs (SI), the
  positions of the interface DOFs among them and the ground influence ``ι``
  (the client applies ``−M ι ü_g`` to it);
* the specimen at the interface: its mass (whose ground inertia
  ``−m ι ü_g`` is the client's to apply as a nodal load: the specimen does
  not feel the ground), damping and stiffness (what ``getInitialStiff`` and
  ``getTangentStiff`` answer);
* ``ideal_inertia``: the specimen mass an ideal loading system of the lab
  leaves out of its measured forces (its partition carries it); the site adds
  ``ideal_inertia · ẍ`` to those forces so that the client's model is the same
  with and without ``--ideal``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vlab.errors import InputError

__all__ = ["SiteInterface", "site_interface", "describe_keys", "SERVABLE"]


@dataclass(frozen=True)
class SiteInterface:
    """The interface of a servable lab.

    Attributes
    ----------
    dofs : tuple of str
        Interface DOF names (the element's nodes, in order).
    substructure_dofs : tuple of str
        DOFs of the numerical substructure.
    interface_index : tuple of int
        Position of each interface DOF in ``substructure_dofs``.
    M, C, K : ndarray
        Numerical substructure, kg, N·s/m, N/m.
    iota : ndarray
        Ground influence of the substructure's DOFs.
    specimen_mass, specimen_damping, specimen_stiffness : ndarray, shape (n, n)
        The specimen at the interface, kg, N·s/m, N/m.
    ideal_inertia : ndarray, shape (n, n)
        Mass an ideal loading system leaves out of its forces, kg.
    loading_reads_state : bool
        The lab's loading system reads its partition's integrator state (kept on
        the target path by the site).
    stiffness_source : str
        Where the specimen stiffness comes from.
    notes : tuple of str
        What the client must know (one line each).
    """

    dofs: tuple
    substructure_dofs: tuple
    interface_index: tuple
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    iota: np.ndarray
    specimen_mass: np.ndarray
    specimen_damping: np.ndarray
    specimen_stiffness: np.ndarray
    ideal_inertia: np.ndarray
    stiffness_source: str = "nominal"
    notes: tuple = ()
    loading_reads_state: bool = False


def _vrths(p) -> SiteInterface:
    from vlab.labs import vrths_benchmark as vb
    num = vb.numerical_structure(p)
    nom = vb.nominal_plant(p)
    one = np.ones((1, 1))
    return SiteInterface(
        dofs=(num.dof_names[vb.DOF],), substructure_dofs=tuple(num.dof_names),
        interface_index=(vb.DOF,), M=np.array(num.M), C=np.array(num.C), K=np.array(num.K),
        iota=np.array(num.iota, float), specimen_mass=nom.m_e * one,
        specimen_damping=nom.c_e * one, specimen_stiffness=nom.k_e * one,
        ideal_inertia=np.zeros((1, 1)), stiffness_source="nominal specimen (k_e)")


def _lehigh(lab):
    def build(p) -> SiteInterface:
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
    return build


def _lehigh3(p):
    from vlab.labs.lehigh import LEHIGH_3STORY
    return _lehigh(LEHIGH_3STORY)(p)


def _lehigh9(p):
    from vlab.labs.lehigh import LEHIGH_9STORY
    return _lehigh(LEHIGH_9STORY)(p)


#: preset id → builder of its interface
SERVABLE = {"vrths-benchmark": _vrths, "lehigh-3story": _lehigh3, "lehigh-9story": _lehigh9}
_WHY_NOT = {
    "berkeley-insulator": "its shake table reproduces the absolute motion x_g + u of the interface, "
                          "and the genericClient protocol carries displacements relative to the "
                          "ground only",
}


def site_interface(preset, p) -> SiteInterface:
    """The interface of a preset lab, or InputError saying why it cannot be served.

    Parameters
    ----------
    preset : vlab.labs.Preset
    p : vlab.params.ParamSet
        The lab's parameters.
    """
    if preset.id in SERVABLE:
        return SERVABLE[preset.id](p)
    why = _WHY_NOT.get(preset.id, f"its partition is {preset.partition}-based (the site imposes "
                                  "displacements on a specimen on a fixed reaction)")
    raise InputError(f"lab {preset.id!r} cannot be served: {why}; servable labs: "
                     f"{', '.join(SERVABLE)}")


def _matrix(a) -> list:
    return [[float(v) for v in row] for row in np.atleast_2d(a)]


def describe_keys(preset, p=None) -> dict:
    """The ``vlab describe --json`` entries of a servable lab (empty dict otherwise).

    Parameters
    ----------
    preset : vlab.labs.Preset
    p : vlab.params.ParamSet, optional
        Parameters (default: the preset's).
    """
    if preset.id not in SERVABLE:
        return {}
    from vlab.params import ParamSet
    s = site_interface(preset, p if p is not None else ParamSet(preset.params, None))
    return {
        "interface": list(s.dofs),
        "substructure": {"dofs": list(s.substructure_dofs), "mass": _matrix(s.M),
                         "damping": _matrix(s.C), "stiffness": _matrix(s.K),
                         "ground_influence": [float(v) for v in s.iota],
                         "interface_index": list(s.interface_index)},
        "specimen": {"mass": _matrix(s.specimen_mass), "damping": _matrix(s.specimen_damping),
                     "stiffness": _matrix(s.specimen_stiffness),
                     "stiffness_source": s.stiffness_source, "notes": list(s.notes)},
    }
