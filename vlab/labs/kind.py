"""The lab protocol: what every lab — a preset or a lab file of a generic kind — offers.

A :class:`~vlab.labs.Preset` is one lab as data (id, channels, parameters,
defaults); its ``kind`` is a :class:`LabKind`, the code behind it. Every
command asks the kind, never a table keyed by preset id and never an
attribute found by name:

* the five methods every lab has — :meth:`~LabKind.loop_steps`,
  :meth:`~LabKind.build_physical`, :meth:`~LabKind.actuator_specs`,
  :meth:`~LabKind.assemble`, :meth:`~LabKind.add_outputs` — are abstract;
* the rest are capabilities with a default: an empty report section, no
  sweep metrics, the generic sweep plot, and :class:`NotOffered` (an
  :class:`~vlab.errors.InputError`, so the CLI exits 2 with one line) for
  ``identify``, ``stability``, ``plan`` and ``serve``. :meth:`LabKind.offers`
  says whether a kind overrides one of them.

A preset whose code is module functions binds them in a small subclass
(``loop_steps = staticmethod(loop_steps)`` …); a class-shaped lab (Lehigh's
:class:`~vlab.labs.lehigh.lab.LehighLab`, the generic kinds) subclasses
:class:`LabKind` directly.
"""

from __future__ import annotations

import abc
from typing import Any, Callable, Mapping, Optional

import numpy as np

from vlab.errors import InputError

__all__ = ["LabKind", "NotOffered"]


class NotOffered(InputError):
    """A lab does not offer a capability (identification, stability, plan, serve …)."""


class LabKind(abc.ABC):
    """The code behind one lab (or one family of labs built from lab files).

    Every method takes the lab's :class:`~vlab.params.ParamSet` ``p`` (the
    preset's parameters with ``--set`` applied) first.

    Attributes
    ----------
    output_meanings : dict
        ``{output name: one line}`` shown by ``vlab describe``.
    specimen_files : dict
        ``{parameter key: shipped asset name}`` of the MJCF files the lab
        reads (``specimen.file``, ``specimen.rig_file``); ``vlab init-lab``
        copies them.
    feedback_sensors : dict
        ``{loading channel: sensor}``: the transducer each channel is
        controlled on, where it is not the channel's LVDT (a force channel on
        its load cell); ``--fault sensor-stuck:CHANNEL`` fails that one.
    sweep_summary : tuple of str
        Metrics ``vlab sweep`` prints in its summary table (default: the
        first columns of the results).
    not_servable_because : str
        Why ``vlab serve`` refuses the lab, when it does not offer
        :meth:`site_interface` (one clause).
    plan_assumptions : str
        What :meth:`plan_demands` assumes (``vlab plan`` prints it).
    identify_assumptions, stability_assumptions : str or None
        What :meth:`identify` and :meth:`stability` assume, when their result
        does not say it itself (``assumptions``; ``vlab identify`` and ``vlab
        stability`` print it).
    """

    output_meanings: Mapping[str, str] = {}
    specimen_files: Mapping[str, str] = {}
    feedback_sensors: Mapping[str, str] = {}
    sweep_summary: tuple = ()
    not_servable_because: str = ("its partition does not impose displacements on a specimen on a "
                                 "fixed reaction")
    plan_assumptions: str = ("reference simulation with an ideal loading system (the specimen "
                             "follows the computed response exactly); nominal parameters")
    identify_assumptions: Optional[str] = None
    stability_assumptions: Optional[str] = None

    # ------------------------------------------------------------------ every lab
    @abc.abstractmethod
    def loop_steps(self, p) -> tuple[float, float]:
        """The control step and the physics step, s (the second divides the first)."""

    @abc.abstractmethod
    def build_physical(self, p, ideal: bool = False):
        """The physical half as a ``mujoco.MjSpec`` (what ``vlab export-mjcf`` writes).

        Parameters
        ----------
        p : ParamSet
        ideal : bool
            The model the ideal loading system drives (may differ: a
            prescribed joint instead of an oil column).
        """

    @abc.abstractmethod
    def actuator_specs(self, p) -> tuple:
        """The :class:`~vlab.loading.hydraulics.HydraulicActuatorSpec` of every loading channel.

        In the order of the preset's ``actuators``; their capacities are the
        report's ``limits``.
        """

    @abc.abstractmethod
    def assemble(self, p, ground_acc: np.ndarray, compensator: Any, ideal: bool,
                 rng: np.random.Generator) -> tuple[Any, Any, dict]:
        """The partition, the loading system and the report entries of one run.

        Parameters
        ----------
        p : ParamSet
        ground_acc : ndarray
            Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
        compensator : object or dict
            The primary channel's compensator, or ``{channel: compensator}``,
            or a MIMO controller (ignored with ``ideal``).
        ideal : bool
            Ideal loading system and exact sensors.
        rng : numpy.random.Generator
            Every random element of the run (sensor noise …).

        Returns
        -------
        partition, loading, info
            Following :class:`vlab.hybrid.loop.Partition` and
            :class:`vlab.hybrid.loop.LoadingSystem` (both also have
            ``columns()`` and ``bind(record)``; the loading system records
            ``CH.target``, ``CH.command``, ``CH.measured`` of every channel
            and, realistic, ``CH.stroke``, ``CH.velocity``, ``CH.force``);
            ``info`` is merged into the report.
        """

    @abc.abstractmethod
    def add_outputs(self, p, record, ground_acc: np.ndarray) -> None:
        """Add ``hybrid.OUT``, ``reference.OUT`` and ``reference_target.OUT`` after the run.

        For every name of :meth:`output_names` (or the preset's ``outputs``).

        Parameters
        ----------
        p : ParamSet
        record : vlab.record.Record
        ground_acc : ndarray
            The target ground acceleration, samples at t = 0 … the last step.
        """

    # ------------------------------------------------------------------ report
    def output_names(self, p) -> Optional[tuple]:
        """The named outputs when they depend on the parameters; None: the preset's ``outputs``."""
        return None

    def extra_report(self, p, record, ideal: bool) -> dict:
        """The lab's own report sections (benchmark criteria, strains …); default none."""
        return {}

    def table_acceleration(self, p, record, ground_acc: np.ndarray, dt: float):
        """The shake table's acceleration and the acceleration it was asked for (report's table fidelity).

        Parameters
        ----------
        p : ParamSet
        record : Record
            The run's record (its table columns).
        ground_acc : ndarray
            The target ground acceleration at the loop samples, m/s².
        dt : float
            Loop step, s.

        Returns
        -------
        tuple or None
            ``(measured, target, follows_motion)``: the table accelerometer and
            its target acceleration at the loop samples (t = 0 first), m/s², and
            whether that target is the motion's own reference (False: the table
            follows a computed support, whose motion is not the ground's).
            None (the default) for a lab without a table.
        """
        return None

    # ------------------------------------------------------------------ sweep
    def sweep_defaults(self, p) -> dict:
        """Defaults of a sweep of this lab (e.g. ``{"pga_g": …}``); default none."""
        return {}

    def sweep_metrics(self, p, result) -> dict:
        """The lab's own columns of one case's row in ``results.csv``; default none."""
        return {}

    def sweep_plot(self, rows: list, path) -> None:
        """Draw ``sweep.png`` the lab's way (without it, ``vlab sweep`` draws its generic plot)."""
        raise NotOffered("no sweep plot of its own")

    # ------------------------------------------------------------------ capabilities
    def plant_model(self, p):
        """The identified model of the channels a compensator (or MIMO controller) drives."""
        raise NotOffered("this lab has no plant model of its channels")

    def identify(self, p, seed: Optional[int] = None) -> dict:
        """Virtual identification of the loading system with the specimen on (``vlab identify``).

        Returns
        -------
        dict
            ``freq_hz``, ``frf``, ``coherence``, ``model`` (a python-control
            transfer function), ``delay_s``, ``equivalent_delay_s``,
            ``fit_error_pct``, ``channel`` and the lab's own figures
            (:func:`vlab.planning.write_identification` writes them).
        """
        raise NotOffered("no virtual identification yet")

    def stability(self, p, compensator: Any = None, seed: Optional[int] = None,
                  n_samples: int = 200, scheduler: Optional[str] = None) -> dict:
        """Critical and expected delay of the partition with its loading system (``vlab stability``).

        Returns
        -------
        dict
            See :func:`vlab.planning.stability_lab`.
        """
        raise NotOffered("no stability prediction yet")

    def plan_demands(self, p, ground: np.ndarray, dt: float) -> tuple[Callable, bool]:
        """Demand histories for ``vlab plan`` from the reference simulation.

        Parameters
        ----------
        p : ParamSet
        ground : ndarray
            The applied ground acceleration at the loop rate, m/s².
        dt : float
            Control step, s.

        Returns
        -------
        demands : callable
            ``demands(scale) -> list of vlab.demand_plan.Demand`` for the
            motion times ``scale``.
        nonlinear : bool
            Whether the response is not proportional to the motion (the
            safe scale is then searched with one simulation a step).
        """
        raise NotOffered("no demand prediction yet")

    def site_interface(self, p):
        """The :class:`vlab.serve.interface.SiteInterface` ``vlab serve`` exposes."""
        raise NotOffered(f"it cannot be served: {self.not_servable_because}")

    # ------------------------------------------------------------------ queries
    def offers(self, capability: Callable) -> bool:
        """Whether this lab implements an optional capability.

        Parameters
        ----------
        capability : function
            One of ``LabKind.identify``, ``LabKind.stability``,
            ``LabKind.plan_demands``, ``LabKind.site_interface``,
            ``LabKind.plant_model``, ``LabKind.sweep_plot``.
        """
        return getattr(type(self), capability.__name__) is not capability
