"""The preset labs: each one a lab test as data (parameters, hardware, partition).

A lab is a :class:`Preset` — its id, channels, parameters and defaults — whose
``kind`` is a :class:`~vlab.labs.kind.LabKind`: the code behind it, one
declared protocol (:mod:`vlab.labs.kind`) that every command asks.

Every preset is a lab file, ``vlab/labs/<preset>/lab.toml`` (:func:`shipped_lab_file`),
of the kind its code declares: a package ``vlab/labs/<name>/`` (one concern per
module: ``parameters``, ``specimen``, ``loading``, ``commissioning``,
``structure``, ``analysis``, ``planning`` …) whose ``preset()`` returns the
declaration (:func:`code_preset`). :func:`get_preset` reads the shipped lab
file over that declaration — the file's values are the preset's — or any other
lab file (:mod:`vlab.labfile`).

A preset may instead be a lab file of a generic kind (vrths-benchmark:
``kind = "displacement"`` plus its seed's analysis,
:mod:`vlab.labs.displacement.seed`): then the file itself is the declaration,
and its package holds only that analysis.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import importlib
from pathlib import Path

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


#: preset id → ``module:function`` returning the Preset its code declares (imported when first
#: asked for)
_MODULES: dict[str, str] = {
    "jhu-4story": "vlab.labs.jhu_4story:preset",
    "lehigh-3story": "vlab.labs.lehigh:preset_3story",
    "lehigh-9story": "vlab.labs.lehigh:preset_9story",
    "ub-3story": "vlab.labs.ub_3story:preset",
    "berkeley-insulator": "vlab.labs.berkeley_insulator:preset",
    "vrths-benchmark": "vlab.labs.vrths_benchmark:preset",
}
_CODE: dict[str, Preset] = {}
_CACHE: dict[str, Preset] = {}
PRESET_IDS = tuple(_MODULES)


def shipped_lab_file(lab_id: str) -> Path:
    """The lab file a preset ships as: ``vlab/labs/<preset id with underscores>/lab.toml``.

    Parameters
    ----------
    lab_id : str
        A preset id.
    """
    return Path(__file__).parent / lab_id.replace("-", "_") / "lab.toml"


def code_preset(lab_id: str) -> Preset:
    """The preset ``lab_id`` as its code declares it (the kind a lab file of ``kind = lab_id`` builds on).

    Parameters
    ----------
    lab_id : str
        A preset id.
    """
    if lab_id not in _MODULES:
        raise InputError(f"unknown lab {lab_id!r}; available: {', '.join(PRESET_IDS)}")
    if lab_id not in _CODE:
        module, function = _MODULES[lab_id].split(":")
        _CODE[lab_id] = getattr(importlib.import_module(module), function)()
    return _CODE[lab_id]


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
        shipped = load_lab_file(shipped_lab_file(lab_id))
        _CACHE[lab_id] = dataclasses.replace(shipped, source=code_preset(lab_id).source)
    return _CACHE[lab_id]
