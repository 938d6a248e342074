"""The preset labs: each one a lab test as data (parameters, hardware, partition).

A lab is a module ``vlab/labs/<name>.py`` or a package ``vlab/labs/<name>/`` (one
concern per module: ``parameters``, ``specimen``, ``loading``, ``commissioning``,
``structure``, ``analysis`` …, its ``__init__`` re-exporting the protocol) that provides:

``PARAMS``
    tuple of :class:`vlab.params.Param` (everything ``--set`` may change);
``ACTUATORS``, ``OUTPUTS``
    names of the loading channels and of the outputs compared with the reference;
``preset() -> Preset``
    the preset's description (registered below by id);
``loop_steps(p) -> (dt_control, dt_physics)``;
``build_physical(p, ideal=False) -> mujoco.MjSpec``
    the physical half, built with MjSpec (``vlab export-mjcf``);
``actuator_specs(p)``
    the :class:`~vlab.loading.hydraulics.HydraulicActuatorSpec` of each channel of
    ``ACTUATORS`` (capacities for the report's ``limits``);
``assemble(p, ground_acc, compensator, ideal, rng) -> (partition, loading, info)``
    a partition and a loading system following the protocols of
    :mod:`vlab.hybrid.loop` (both also have ``columns()`` and ``bind(record)``; the
    loading system records ``NAME.target``, ``NAME.command``, ``NAME.measured`` for
    every channel, and ``NAME.stroke``, ``NAME.velocity``, ``NAME.force`` on a
    realistic run), plus a dict merged into the report;
``outputs(p, record, ground_acc)``
    adds ``hybrid.OUT``, ``reference.OUT`` and ``reference_target.OUT`` columns for
    every name of ``OUTPUTS`` after the run;
``extra_report(p, record, ideal) -> dict`` (optional)
    lab-specific report entries (benchmark criteria …);
``outputs_for(p) -> tuple`` (optional)
    the named outputs when they depend on the parameters (default ``OUTPUTS``).
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib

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
        The module implementing the lab (see this package's docstring).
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
    module: object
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


#: preset id → the module implementing it (each has a ``preset()`` function)
_MODULES: dict[str, str] = {
    "jhu-4story": "vlab.labs.jhu_4story",
    "lehigh-3story": "vlab.labs.lehigh.three_story",
    "lehigh-9story": "vlab.labs.lehigh.nine_story",
    "ub-3story": "vlab.labs.ub_3story",
    "berkeley-insulator": "vlab.labs.berkeley_insulator",
    "vrths-benchmark": "vlab.labs.vrths_benchmark",
}
_CACHE: dict[str, Preset] = {}
PRESET_IDS = tuple(_MODULES)


def get_preset(lab_id: str) -> Preset:
    """The preset ``lab_id``, or the lab a lab file (``*.toml``) describes.

    Raise InputError listing the ids when unknown (:mod:`vlab.labfile` for the
    errors of a lab file).
    """
    from vlab.labfile import is_lab_file, load_lab_file
    if is_lab_file(lab_id):
        return load_lab_file(lab_id)
    if lab_id not in _MODULES:
        raise InputError(f"unknown lab {lab_id!r}; available: {', '.join(PRESET_IDS)}")
    if lab_id not in _CACHE:
        _CACHE[lab_id] = importlib.import_module(_MODULES[lab_id]).preset()
    return _CACHE[lab_id]
