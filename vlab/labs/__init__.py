"""The preset labs: each one a lab test as data (parameters, hardware, partition).

A lab is a :class:`Preset` — its id, channels, parameters and defaults — whose
``kind`` is a :class:`~vlab.labs.kind.LabKind`: the code behind it, one
declared protocol (:mod:`vlab.labs.kind`) that every command asks. A preset is
a package ``vlab/labs/<name>/`` (one concern per module: ``parameters``,
``specimen``, ``loading``, ``commissioning``, ``structure``, ``analysis`` …)
whose ``preset()`` returns its Preset; :func:`get_preset` finds it by id, or
reads a lab file (:mod:`vlab.labfile`).
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib

from vlab.errors import InputError
from vlab.params import Param

from .kind import LabKind, NotOffered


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
    kind : vlab.labs.kind.LabKind
        The code behind the lab (:mod:`vlab.labs.kind`).
    compensated_channels : tuple of str
        Channels that take a compensator (``compensator={channel: …}``); the first is
        the one ``--compensator`` sets. Default: the last actuator.
    mimo_channels : tuple of str
        Channels one MIMO controller drives together (``--compensator`` then takes
        a controller with ``channels``, :mod:`vlab.controllers.mimo`); empty when
        the lab drives each channel on its own.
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
    kind: LabKind
    compensated_channels: tuple[str, ...] = ()
    mimo_channels: tuple[str, ...] = ()

    @property
    def primary_channel(self) -> str:
        """The channel that ``--compensator`` sets."""
        return (self.compensated_channels or self.actuators[-1:])[0]


def compensators_with(*lab_specific) -> dict:
    """The library's compensators plus those designed for one lab."""
    from vlab.controllers.library import COMPENSATORS
    out = dict(COMPENSATORS)
    out.update({c.name: c for c in lab_specific})
    return out


#: preset id → ``module:function`` returning its Preset (imported when first asked for)
_MODULES: dict[str, str] = {
    "jhu-4story": "vlab.labs.jhu_4story:preset",
    "lehigh-3story": "vlab.labs.lehigh:preset_3story",
    "lehigh-9story": "vlab.labs.lehigh:preset_9story",
    "ub-3story": "vlab.labs.ub_3story:preset",
    "berkeley-insulator": "vlab.labs.berkeley_insulator:preset",
    "vrths-benchmark": "vlab.labs.vrths_benchmark:preset",
}
_CACHE: dict[str, Preset] = {}
PRESET_IDS = tuple(_MODULES)


def get_preset(lab_id) -> Preset:
    """The preset ``lab_id``, or the lab a lab file (``*.toml``) describes.

    A :class:`Preset` is returned as it is. Raise InputError listing the ids
    when unknown (:mod:`vlab.labfile` for the errors of a lab file).
    """
    from vlab.labfile import is_lab_file, load_lab_file
    if isinstance(lab_id, Preset):
        return lab_id
    if is_lab_file(lab_id):
        return load_lab_file(lab_id)
    if lab_id not in _MODULES:
        raise InputError(f"unknown lab {lab_id!r}; available: {', '.join(PRESET_IDS)}")
    if lab_id not in _CACHE:
        module, function = _MODULES[lab_id].split(":")
        _CACHE[lab_id] = getattr(importlib.import_module(module), function)()
    return _CACHE[lab_id]
