"""A seed's own analysis on a displacement lab: what a published test adds to the kind.

A lab file of ``kind = "displacement"`` may name one in ``[lab]``::

    [lab]
    kind = "displacement"
    analysis = "vlab.labs.vrths_benchmark:VrthsAnalysis"   # MODULE:NAME, a SeedAnalysis class

The kind then asks that object, through the methods declared here (and only
these), for what its seed's paper defines beyond the lab file: parameters of
its own (vrths-benchmark's ``case`` and plant uncertainty), the numerical
substructure those parameters give, the plant a run builds (drawn per seed),
the model the compensators are reset with (the plant identified on the
virtual set-up), the report's sections, the reference a run is compared with
and the seed's own ``identify``, ``stability``, ``plan`` and ``serve``.

:class:`SeedAnalysis` itself is the kind without additions: every method's
default is what the kind does for a lab file that names no analysis.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from . import DisplacementLab

__all__ = ["RunPlant", "SeedAnalysis", "load_analysis"]


@dataclass(frozen=True)
class RunPlant:
    """What one run builds, where it is not the lab file's nominal set-up.

    Attributes
    ----------
    params : dict
        ``{parameter key: value}`` replacing the run's values (e.g. a drawn
        ``servo.a3``); the keys must be declared.
    specimen : dict
        ``{MJCF joint: {"stiffness": N/m, "damping": N·s/m}}``: edits of the
        specimen file's joints for this run (e.g. a drawn specimen stiffness).
    record : dict
        ``{column: value}`` recorded once for the run (e.g. the specimen as built).
    report : dict
        Report sections of the run (``plant`` …).
    data : Any
        The analysis's own description of the plant (vrths-benchmark's
        :class:`~vlab.labs.vrths_benchmark.plant.PlantParameters`).
    ideal_strokes : bool
        An ``--ideal`` run checks the channels' strokes too (the kind's does not).
    """

    params: dict = field(default_factory=dict)
    specimen: dict = field(default_factory=dict)
    record: dict = field(default_factory=dict)
    report: dict = field(default_factory=dict)
    data: Any = None
    ideal_strokes: bool = False


#: the nominal set-up of the lab file
NOMINAL = RunPlant()


class SeedAnalysis:
    """The hooks of a seed's analysis; each default is the kind's own behaviour.

    Every method takes the :class:`~vlab.labs.displacement.DisplacementLab`
    ``lab`` and the run's :class:`~vlab.params.ParamSet` ``p``.

    Attributes
    ----------
    plan_assumptions, identify_assumptions, stability_assumptions : str or None
        What the analysis's ``plan``, ``identify`` and ``stability`` assume
        (None: the kind's, :class:`~vlab.labs.kind.LabKind`).
    """

    plan_assumptions: Optional[str] = None
    identify_assumptions: Optional[str] = None
    stability_assumptions: Optional[str] = None

    def params(self) -> tuple:
        """The analysis's own ``--set`` parameters (:class:`~vlab.params.Param`)."""
        return ()

    def outputs(self, lab: "DisplacementLab"):
        """The lab's output names, or None for the kind's ``floorI.disp`` / ``floorI.abs_acc``."""
        return None

    def applied_ground(self, lab: "DisplacementLab", p, ground_acc: np.ndarray) -> np.ndarray:
        """The ground acceleration the run applies (default: the motion as given), m/s².

        A seed whose test scales its motion (an intensity, a similitude time
        scale on the loop grid) does it here; the partition, the devices' law
        and the outputs see the result.
        """
        return ground_acc

    def partition(self, lab: "DisplacementLab", p, ground_acc: np.ndarray, ideal: bool):
        """The run's partition (default: the kind's, :meth:`DisplacementLab.partition`).

        ``ground_acc`` is :meth:`applied_ground`'s.
        """
        return lab.partition(p, ground_acc, ideal)

    def device_law(self, lab: "DisplacementLab", p):
        """A regulated law made by the seed (its ``kernel``, ``reset``), or None for the kind's.

        Used by ``loading.ideal = "path"``'s devices (:mod:`.path`).
        """
        return None

    def compensators(self, lab: "DisplacementLab") -> tuple:
        """The seed's own compensators offered besides the library's (``name`` each; default none)."""
        return ()

    def sensors(self, lab: "DisplacementLab", p, ideal: bool) -> list:
        """The realistic DAQ channels in their order (noise is drawn in it; default the kind's).

        A seed's list keeps the kind's names ``CH.lvdt`` and ``CH.load_cell``.
        """
        return lab.sensors(p, ideal)

    def device_noise(self, lab: "DisplacementLab", p, rng: np.random.Generator, n_steps: int):
        """The devices' load-cell and current-monitor noise, shape (n_steps + 2, n, 2), or None.

        None (default): the kind's draw (:meth:`~.devices.LabDevices.draw_noise`),
        after the sensors'. A seed whose test drew them otherwise (their order) does it here.
        """
        return None

    def controllers(self, lab: "DisplacementLab", p, compensator, run: RunPlant):
        """The command path of a realistic run (default the kind's, :func:`.loading.controller_set`).

        Whatever it returns has ``step(t, targets, measured, out)``; anything
        but a :class:`~.loading.ControllerSet` runs the plain loop.
        """
        from .loading import controller_set
        return controller_set(lab, p, compensator, run)

    def pure_delay_loading(self, lab: "DisplacementLab", p, partition, ground_acc: np.ndarray,
                           n_steps: int):
        """The seed's own loading for ``actuator.model = pure-delay``, or None (the kind's)."""
        return None

    def interlock(self, lab: "DisplacementLab", p, specimen):
        """An interlock of the seed's checked after the actuators' (``check(t)``), or None."""
        return None

    def add_outputs(self, lab: "DisplacementLab", p, record, ground_acc: np.ndarray) -> None:
        """The run's outputs (default: the kind's floors and reference, :meth:`DisplacementLab.kind_add_outputs`)."""
        lab.kind_add_outputs(p, record, ground_acc)

    def numerical(self, lab: "DisplacementLab", p):
        """The numerical substructure of these parameters (default: ``[substructure]``)."""
        return lab.numerical

    def run_plant(self, lab: "DisplacementLab", p, ideal: bool,
                  rng: Optional[np.random.Generator]) -> RunPlant:
        """The set-up one run builds (default: the lab file's, :data:`NOMINAL`).

        Parameters
        ----------
        lab, p
        ideal : bool
            An ``--ideal`` run.
        rng : numpy.random.Generator or None
            The run's generator: what is drawn here comes before the sensor noise.
        """
        return NOMINAL

    def channel_plant(self, lab: "DisplacementLab", p, ch, run: RunPlant):
        """The model a channel's compensator is reset with (default: the kind's closed form).

        Parameters
        ----------
        lab, p
            ``p`` holds the run's values (:attr:`RunPlant.params` applied).
        ch : Channel
        run : RunPlant
        """
        return lab.closed_form_plant(p, ch)

    def run_report(self, lab: "DisplacementLab", p, run: RunPlant, ideal: bool) -> dict:
        """The report's sections of one run (default: ``structure``, the specimen as read)."""
        return {"structure": lab.structure_info(p)}

    def reference_structure(self, lab: "DisplacementLab", p, record):
        """The structure whose exact response is the run's reference (default: nominal whole)."""
        return lab.whole_structure(p)

    def extra_report(self, lab: "DisplacementLab", p, record, ideal: bool) -> dict:
        """The seed's own report sections after the run (criteria …); default none."""
        return {}

    def identify(self, lab: "DisplacementLab", p, seed=None) -> dict:
        """``vlab identify`` (default: the kind's closed servo loops, :mod:`.planning`)."""
        from .planning import identify
        return identify(lab, p, seed)

    def stability(self, lab: "DisplacementLab", p, compensator=None, seed=None,
                  n_samples: int = 200, scheduler=None) -> dict:
        """``vlab stability`` (default: the kind's critical delay, :mod:`.planning`)."""
        from .planning import stability
        return stability(lab, p, compensator, seed, n_samples, scheduler)

    def plan_demands(self, lab: "DisplacementLab", p, ground: np.ndarray, dt: float):
        """``vlab plan`` demands (default: the kind's, :mod:`.planning`)."""
        from .planning import plan_demands
        return plan_demands(lab, p, ground, dt)

    def site_interface(self, lab: "DisplacementLab", p):
        """``vlab serve``'s interface (default: the kind's, :mod:`.planning`)."""
        from .planning import site_interface
        return site_interface(lab, p)


def load_analysis(fail, value, base: type = SeedAnalysis):
    """The ``base`` subclass that ``[lab] analysis = "MODULE:NAME"`` names (a new instance).

    Shared by every kind that takes a seed analysis (this module's
    :class:`SeedAnalysis`, :class:`vlab.labs.shake_table.seed.SeedAnalysis`).

    Parameters
    ----------
    fail : callable
        ``fail(message) -> InputError`` naming the lab file.
    value : Any
        The key's value.
    base : type, optional
        The kind's analysis class; the named class must derive from it.
    """
    allowed = f"MODULE:NAME of a {base.__name__} class ({base.__module__})"
    if not isinstance(value, str) or value.count(":") != 1 or not all(value.split(":")):
        raise fail(f"[lab] analysis = {value!r}: expected {allowed}")
    module, name = value.split(":")
    try:
        cls = vars(importlib.import_module(module)).get(name)
    except ImportError as exc:
        raise fail(f"[lab] analysis = {value!r}: cannot import {module!r} ({exc}); expected "
                   f"{allowed}") from None
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise fail(f"[lab] analysis = {value!r}: {name!r} is not a {base.__name__} class in "
                   f"{module!r}; expected {allowed}")
    return cls()
