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

__all__ = ["SiteInterface", "site_interface", "describe_keys"]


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


def site_interface(preset, p) -> SiteInterface:
    """The interface of a lab (:meth:`vlab.labs.kind.LabKind.site_interface`).

    Raise InputError saying why when the lab cannot be served.

    Parameters
    ----------
    preset : vlab.labs.Preset
    p : vlab.params.ParamSet
        The lab's parameters.
    """
    from vlab.labs import PRESET_IDS, LabKind, get_preset
    if preset.kind.offers(LabKind.site_interface):
        return preset.kind.site_interface(p)
    servable = [i for i in PRESET_IDS if get_preset(i).kind.offers(LabKind.site_interface)]
    raise InputError(f"lab {preset.id!r} cannot be served: {preset.kind.not_servable_because}; "
                     f"servable presets: {', '.join(servable)}")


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
    from vlab.labs import LabKind
    if not preset.kind.offers(LabKind.site_interface):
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
