"""The benchmark's uncertain plant.

Its parameters, nominal values, random draws and transfer function.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from vlab.params import ParamSet


@dataclass(frozen=True)
class PlantParameters:
    """The benchmark plant's parameters (one draw or the nominal set).

    Attributes
    ----------
    gain : float
        Reference gain of the servo-controller, –.
    a1b0 : float
        Servo-valve gain a1·β0, N/(s·m) per metre of error (``q`` in N/s).
    a2 : float
        Natural velocity feedback, N/m (the oil-column stiffness).
    a3 : float
        Actuator pole (leakage), 1/s.
    b1, b2 : float
        Servo-valve denominator ``s² + β1 s + β2``, 1/s and 1/s².
    m_e, c_e, k_e : float
        Specimen mass (kg), damping (N·s/m), stiffness (N/m).
    """

    gain: float
    a1b0: float
    a2: float
    a3: float
    b1: float
    b2: float
    m_e: float
    c_e: float
    k_e: float

    def as_dict(self) -> dict:
        """The values by name (for reports)."""
        return {k: float(getattr(self, k)) for k in
                ("gain", "a1b0", "a2", "a3", "b1", "b2", "m_e", "c_e", "k_e")}


def _channel(lab):
    return lab.channels[0]


def servo_key(p: ParamSet, lab, what: str) -> str:
    """The parameter holding the benchmark channel's ``what`` (its own override, or the lab's)."""
    from vlab.labs.displacement.schema import CHANNEL_OVERRIDES
    own = _channel(lab).key(what)
    return own if own in p.declared else CHANNEL_OVERRIDES[what]


def nominal_plant(p: ParamSet, lab=None) -> PlantParameters:
    """The nominal plant: the channel's benchmark servo and the specimen read from the MJCF.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    lab : DisplacementLab, optional
        Default: the preset's.
    """
    from .parameters import shipped_lab
    return _nominal(lab or shipped_lab(), tuple(sorted(p.values.items())))


@functools.lru_cache(maxsize=64)
def _nominal(lab, items: tuple) -> PlantParameters:
    """:func:`nominal_plant` per lab and parameter values (the MJCF compiled once, not per draw)."""
    p = ParamSet(lab.PARAMS)
    p.values.update(dict(items))
    ch = _channel(lab)
    b = lab.benchmark_servo(p, ch, lab.oil_column_stiffness(p)[0])
    m, c, k = lab.specimen_linear(p)
    return PlantParameters(b["gain"], b["a1b0"], b["a2"], b["a3"], b["b1"], b["b2"], m, c, k)


def _seed_given(rng: np.random.Generator) -> bool:
    """Whether ``rng`` was made from a user's integer seed (not from OS entropy).

    ``default_rng(None)`` draws 128 bits of entropy; a seed typed by a user is
    far below 2⁶⁴. (``assemble`` receives the generator, not the seed.)
    """
    ss = getattr(rng.bit_generator, "seed_seq", None)
    ent = getattr(ss, "entropy", None)
    return isinstance(ent, (int, np.integer)) and 0 <= int(ent) < 2 ** 64


def draw_plant(p: ParamSet, rng: np.random.Generator, lab=None) -> PlantParameters:
    """One plant drawn from the published uncertainty (normal; a3 kept ≥ 0).

    Parameters
    ----------
    p : ParamSet
    rng : numpy.random.Generator
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    PlantParameters
        ``a3, β1, β2, k_e`` drawn in this order; ``c_e`` follows ``k_e`` at
        the nominal damping ratio (the specimen file's ``c/(2√(k m))``).
    """
    nom = nominal_plant(p, lab)
    zeta = nom.c_e / (2 * math.sqrt(nom.k_e * nom.m_e))
    a3 = max(0.0, nom.a3 + p["uncertainty.a3_std"] * rng.standard_normal())
    b1 = max(0.0, nom.b1 + p["uncertainty.b1_std"] * rng.standard_normal())
    b2 = max(1.0, nom.b2 + p["uncertainty.b2_std"] * rng.standard_normal())
    ke = max(1.0, nom.k_e + p["uncertainty.ke_std"] * rng.standard_normal())
    ce = 2 * zeta * math.sqrt(ke * nom.m_e)
    return replace(nom, a3=float(a3), b1=float(b1), b2=float(b2), k_e=float(ke), c_e=float(ce))


def plant_tf(pp: PlantParameters):
    """The benchmark's closed form ``G(s)`` (command → measured displacement).

    Parameters
    ----------
    pp : PlantParameters

    Returns
    -------
    control.TransferFunction
        ``gain·feedback(Gs·feedback(Ga·Gest, a2·s), 1)``, expanded: all-pole,
        fifth order.
    """
    from vlab.labs.displacement.servo import benchmark_plant_tf
    return benchmark_plant_tf(pp.as_dict(), pp.m_e, pp.c_e, pp.k_e)


def _plant_for_run(p: ParamSet, rng: np.random.Generator, lab=None
                   ) -> tuple[PlantParameters, bool]:
    mode = p["uncertainty.mode"]
    sampled = mode == "sampled" or (mode == "auto" and _seed_given(rng))
    return (draw_plant(p, rng, lab) if sampled else nominal_plant(p, lab)), sampled


def _plant_for_seed(p: ParamSet, seed: int | None, lab=None) -> PlantParameters:
    """The plant ``rehearse --seed seed`` builds (its generator's first draws)."""
    return _plant_for_run(p, np.random.default_rng(seed), lab)[0] if seed is not None or \
        p["uncertainty.mode"] == "sampled" else nominal_plant(p, lab)


def run_plant(p: ParamSet, pp: PlantParameters, lab=None, report: dict | None = None):
    """The :class:`~vlab.labs.displacement.seed.RunPlant` that builds ``pp`` on the lab file.

    The servo's ``a3, β1, β2`` as the run's parameter values, the specimen
    joint's stiffness and damping as edits of the MJCF (when they are not the
    file's), and the specimen as built recorded (``specimen.stiffness`` N/m,
    ``specimen.damping`` N·s/m, ``specimen.mass`` kg: the run's reference).

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
    lab : DisplacementLab, optional
        Default: the preset's.
    report : dict, optional
        The run's report sections.
    """
    from vlab.labs.displacement.seed import RunPlant
    from .parameters import shipped_lab
    lab = lab or shipped_lab()
    nom = nominal_plant(p, lab)
    values = {servo_key(p, lab, k): pp.as_dict()[k] for k in ("a3", "b1", "b2")}
    edits = ({} if (pp.k_e, pp.c_e) == (nom.k_e, nom.c_e) else
             {_channel(lab).coordinate: {"stiffness": pp.k_e, "damping": pp.c_e}})
    m, c, k = lab.specimen_linear(p, RunPlant(specimen=edits))
    return RunPlant(params=values, specimen=edits,
                    record={"specimen.stiffness": k, "specimen.damping": c, "specimen.mass": m},
                    report=report or {}, data=pp, ideal_strokes=True)
