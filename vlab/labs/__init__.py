"""The preset labs: each one a lab test as data (parameters, hardware, partition)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from vlab.errors import InputError
from vlab.params import Param


@dataclass(frozen=True)
class Preset:
    """One preset lab.

    Attributes
    ----------
    id : str
        The preset id (part of the contract, PRODUCT.md).
    title : str
        One line.
    partition : str
        ``displacement``, ``force``, ``unified`` or ``benchmark``.
    source : str
        Where the lab comes from.
    params : tuple of Param
        Everything ``--set`` may change.
    actuators : tuple of str
        Loading channels (tables and actuators), as named in reports.
    sensors : tuple of str
        DAQ channels.
    outputs : tuple of str
        Named outputs compared with the reference simulation.
    compensators : dict
        ``{name: factory}`` accepted by ``--compensator`` (the force/actuator channel).
    default_compensator : str
    default_motion : str
        Motion spec used without ``--motion``.
    default_pga_g : float
        PGA the default motion is scaled to, g.
    module : object
        The module implementing ``assemble``, ``whole_structure``, ``build_physical``
        and ``hybrid_outputs``.
    """

    id: str
    title: str
    partition: str
    source: str
    params: tuple[Param, ...]
    actuators: tuple[str, ...]
    sensors: tuple[str, ...]
    outputs: tuple[str, ...]
    compensators: dict
    default_compensator: str
    default_motion: str
    default_pga_g: float
    module: object


def _compensators(*lab_specific) -> dict:
    """The library's compensators plus those designed for one lab."""
    from vlab.controllers.library import COMPENSATORS
    out = dict(COMPENSATORS)
    out.update({c.name: c for c in lab_specific})
    return out


def _jhu() -> Preset:
    from vlab.controllers.force_control import PseudoInverseFeedforward
    from vlab.labs import jhu_4story as m
    return Preset(
        id="jhu-4story",
        title="first storey of a 4-storey shear building on a shake table, force-controlled "
              "actuator at its top",
        partition="force",
        source="seed 001: Stehman & Nakata, 10NCEE 2014",
        params=m.PARAMS,
        actuators=m.ACTUATORS,
        sensors=("floor1.acc", "floor1.lvdt", "table.lvdt", "table.acc", "force.load_cell"),
        outputs=m.OUTPUTS,
        compensators=_compensators(PseudoInverseFeedforward),
        default_compensator="pseudo-inverse",
        default_motion="synthetic:clough-penzien?duration=20&seed=1",
        default_pga_g=0.2,
        module=m,
    )


_FACTORIES: dict[str, Callable[[], Preset]] = {"jhu-4story": _jhu}
_CACHE: dict[str, Preset] = {}
PRESET_IDS = tuple(_FACTORIES)


def get_preset(lab_id: str) -> Preset:
    """The preset ``lab_id``; raise InputError listing the ids when unknown."""
    if lab_id not in _FACTORIES:
        raise InputError(f"unknown lab {lab_id!r}; available: {', '.join(PRESET_IDS)}")
    if lab_id not in _CACHE:
        _CACHE[lab_id] = _FACTORIES[lab_id]()
    return _CACHE[lab_id]
