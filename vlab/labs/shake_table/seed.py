"""A seed's own analysis on a shake-table lab: what a published test adds to the kind.

A lab file of ``kind = "shake-table"`` may name one in ``[lab]``::

    [lab]
    kind = "shake-table"
    analysis = "MODULE:NAME"     # a SeedAnalysis class (this module's)

The kind then asks that object, through the methods declared here (and only
these), for what its seed's paper defines beyond the lab file: parameters of
its own (``--set`` keys, settable in ``[parameters.*]``), the report's
sections of a run, the seed's own report after the run (criteria, identified
properties …), the structure whose exact response is the reference, and the
seed's own ``identify``, ``stability`` and ``plan`` demands.

:class:`SeedAnalysis` itself is the kind without additions: every method's
default is what the kind does for a lab file that names no analysis. The
loader, :func:`vlab.labs.displacement.seed.load_analysis`, is the displacement
kind's (the same checks and one-line errors).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional

import numpy as np

from vlab.labs.displacement.seed import load_analysis as _load

if TYPE_CHECKING:  # pragma: no cover
    from . import ShakeTableLab

__all__ = ["SeedAnalysis", "load_analysis"]


class SeedAnalysis:
    """The hooks of a seed's analysis; each default is the shake-table kind's own behaviour.

    Every method takes the :class:`~vlab.labs.shake_table.ShakeTableLab`
    ``lab`` and the run's :class:`~vlab.params.ParamSet` ``p``.

    Attributes
    ----------
    plan_assumptions, identify_assumptions, stability_assumptions : str or None
        What the analysis's ``plan``, ``identify`` and ``stability`` assume
        (None: the kind's).
    """

    plan_assumptions: Optional[str] = None
    identify_assumptions: Optional[str] = None
    stability_assumptions: Optional[str] = None

    def params(self) -> tuple:
        """The analysis's own ``--set`` parameters (:class:`~vlab.params.Param`), after the kind's.

        A lab file sets them in ``[parameters.GROUP]`` (key ``GROUP.NAME``).
        """
        return ()

    def run_report(self, lab: "ShakeTableLab", p, ideal: bool) -> dict:
        """The report's sections of one run before it starts (default: ``structure``).

        The kind adds its loading system's sections (``table``,
        ``table_control``, ``force_loop``, ``loading_model``) after these.

        Parameters
        ----------
        lab, p
        ideal : bool
            An ``--ideal`` run.
        """
        return {"structure": lab.structure_info(p)}

    def loading_report(self, lab: "ShakeTableLab", p, ideal: bool, info: dict) -> dict:
        """The run's report sections as the report states them (default: as the kind made them).

        ``info`` holds :meth:`run_report`'s sections and the kind's loading
        sections after them (``table``, ``table_control``, ``force_loop``,
        ``loading_model``); a seed's report may drop or restate some.

        Parameters
        ----------
        lab, p
        ideal : bool
        info : dict
        """
        return info

    def reference_structure(self, lab: "ShakeTableLab", p, record):
        """The structure whose exact response is the run's reference (default: the whole structure).

        Its floors are numbered as the lab's outputs
        (:meth:`~vlab.labs.shake_table.ShakeTableLab.whole_structure`).

        Parameters
        ----------
        lab, p
        record : Record
            The finished run.
        """
        return lab.whole_structure(p)

    # ------------------------------------------------------------- the physical half (the seed's own)
    def check_specimen(self, lab: "ShakeTableLab", p) -> None:
        """Check the specimen file (default: the kind's storeys on chained slide joints).

        A seed whose specimen is another MJCF body tree on the table joint
        checks it here (and supplies :meth:`physical_model`, :meth:`sensors`,
        :meth:`whole_structure`, :meth:`outputs` and :meth:`add_outputs`).
        """
        from .specimen import check_specimen
        check_specimen(lab.cfg, p)

    def specimen_files(self, lab: "ShakeTableLab") -> dict:
        """``{parameter key: shipped asset}`` of the seed's further MJCF files (``init-lab`` copies them).

        Each is a parameter ``specimen.NAME`` set in ``[parameters.specimen]``,
        a path relative to the lab file; default none.
        """
        return {}

    def physical_model(self, lab: "ShakeTableLab", p, ideal: bool = False):
        """The ``mujoco.MjSpec`` of the physical half (default: the file, :func:`.specimen.build_physical`).

        Parameters
        ----------
        lab, p
        ideal : bool
            The ideal loading system's model: the specimen in the table's
            frame (the table welded or absent), the table's acceleration
            imposed as the apparent gravity along x.
        """
        from .specimen import build_physical
        return build_physical(lab.cfg, p, ideal)

    def sensors(self, lab: "ShakeTableLab", p, ideal: bool) -> list:
        """The DAQ channels in their order (noise is drawn in it; default :func:`.specimen.sensors`).

        A seed's list keeps the kind's channel names where the kind reads
        them: ``table.lvdt``, ``table.acc``, ``table.dp_force`` (realistic)
        and ``specimen.load_cell`` (the base force of a computed support).
        """
        from .specimen import sensors
        return sensors(lab.cfg, p, ideal)

    def recorded_sensors(self, lab: "ShakeTableLab") -> tuple:
        """DAQ channels recorded each step as column ``daq.NAME`` (default none; the kind's are its own).

        Parameters
        ----------
        lab
        """
        return ()

    def substructure(self, lab: "ShakeTableLab", p):
        """The computed structure under the specimen (default: the lab file's ``[substructure]``).

        A seed that defines its support by figures of its own (parameters)
        builds it here; it has the file's number of DOFs.
        """
        return lab.cfg.substructure

    def whole_structure(self, lab: "ShakeTableLab", p):
        """The linear whole structure (default the kind's, :func:`.partitions.whole_structure`).

        What the ideal table's ``loop.ideal_physics = stable`` step rule and
        the default reference use.
        """
        return lab.kind_whole_structure(p)

    def specimen_mass(self, lab: "ShakeTableLab", p) -> float:
        """The specimen's mass on the computed DOF, kg (the ideal table's explicit-coupling check).

        Default: the storeys linearised from the MJCF plus the base plate under the load cell.
        """
        from .specimen import linear_specimen, rigid_masses
        return float(np.sum(linear_specimen(lab.cfg, p)[0])) + rigid_masses(lab.cfg, p)[1]

    def moving_mass(self, lab: "ShakeTableLab", p) -> float:
        """The mass the table's oil column moves, kg (the report's ``table.oil_column_hz``).

        Default: the rigid mass on the table plus the storeys linearised from the MJCF.
        """
        from .specimen import linear_specimen, rigid_masses
        return rigid_masses(lab.cfg, p)[0] + float(np.sum(linear_specimen(lab.cfg, p)[0]))

    def table_inertia(self, lab: "ShakeTableLab", p) -> tuple:
        """``(m_table, ((DAQ channel, factor), …))``: the pure-delay table's force ``m_table·a + Σ factor·reading``.

        Default: the rigid mass on the table and each floor's accelerometer
        times the floor's mass (the storeys linearised from the MJCF).
        """
        from .specimen import linear_specimen, rigid_masses
        m = np.diag(linear_specimen(lab.cfg, p)[0])
        return rigid_masses(lab.cfg, p)[0], tuple((f"floor{j + 1}.acc", float(m[j]))
                                                   for j in range(len(lab.cfg.joints)))

    def outputs(self, lab: "ShakeTableLab"):
        """``(names, {name: meaning})`` of the lab's outputs, or None for the kind's ``floorI.*``."""
        return None

    def add_outputs(self, lab: "ShakeTableLab", p, record, ground_acc: np.ndarray) -> None:
        """Add ``hybrid.*``, ``reference.*`` (and ``reference_target.*``) of the outputs.

        Default: the kind's floors against the exact response of
        :meth:`reference_structure` (:func:`.partitions.add_outputs`).
        """
        if lab.unified:
            from .unified import add_outputs as unified_outputs
            unified_outputs(lab, p, record, ground_acc, lab.loop_steps(p)[0])
            return
        from .partitions import add_outputs
        add_outputs(lab.cfg, self.reference_structure(lab, p, record), record, ground_acc,
                    lab.loop_steps(p)[0])

    def recorded_mujoco(self, lab: "ShakeTableLab") -> tuple:
        """``(column, MJCF sensor, component)`` recorded raw (no noise) each realistic step.

        For what the analysis reports and no controller reads (e.g. a
        hold-down's moment); default none.
        """
        return ()

    # ------------------------------------------------------------- the table channel
    def compensators(self) -> tuple:
        """The seed's own compensator classes, offered besides the library's (default none)."""
        return ()

    def table_plant(self, lab: "ShakeTableLab", p, compensator):
        """The :class:`~vlab.controllers.base.PlantModel` the table's compensator is reset with.

        Default: the kind's (:meth:`~vlab.labs.shake_table.ShakeTableLab.table_plant`).
        A seed that identifies its compensators' model otherwise (e.g. on the
        bare table) gives it here; ``compensator`` is the one to be reset.
        """
        return lab.table_plant(p)

    def force_plant(self, lab: "ShakeTableLab", p, compensator):
        """The :class:`~vlab.controllers.base.PlantModel` the force channel's compensator is reset with.

        Used by the unified partition (its compensated channel is the
        actuator). Default: the kind's
        (:meth:`~vlab.labs.shake_table.ShakeTableLab.force_plant`). A seed that
        identifies the channels' delays on its rig gives its model here (and
        may set the compensator's own figures, e.g. the table's delay of a
        cross-compensation); ``compensator`` is the one to be reset.
        """
        return lab.force_plant(p)

    def realistic_report(self, lab: "ShakeTableLab", p, info: dict, compensator) -> dict:
        """The report's sections of a realistic run, after the kind's ``table``/``table_control``.

        Default: ``info`` as the kind made it. ``compensator`` is the table's, reset.
        """
        return info

    def table_acceleration(self, lab: "ShakeTableLab", p, record, ground_acc: np.ndarray,
                           dt: float):
        """The table's acceleration tracking (default the kind's, the accelerometer against its target)."""
        return lab.kind_table_acceleration(p, record, ground_acc, dt)

    def extra_report(self, lab: "ShakeTableLab", p, record, ideal: bool) -> dict:
        """The seed's own report sections after the run (criteria …); default none.

        Parameters
        ----------
        lab, p
        record : Record
            The finished run, outputs added.
        ideal : bool
        """
        return {}

    # ------------------------------------------------------------- sweeps
    #: the sweep summary's columns of the analysis's own (``LabKind.sweep_summary``)
    sweep_summary: tuple = ()

    def sweep_defaults(self, lab: "ShakeTableLab", p) -> dict:
        """Defaults of a sweep of this lab (``LabKind.sweep_defaults``); default none."""
        return {}

    def sweep_metrics(self, lab: "ShakeTableLab", p, result) -> dict:
        """The lab's own columns of a sweep case's row (``LabKind.sweep_metrics``); default none."""
        return {}

    def sweep_plot(self, lab: "ShakeTableLab", rows: list, path) -> None:
        """``sweep.png`` the seed's way (``LabKind.sweep_plot``); default: not offered."""
        from vlab.labs.kind import NotOffered
        raise NotOffered("no sweep plot of its own")

    def identify(self, lab: "ShakeTableLab", p, seed=None) -> dict:
        """``vlab identify`` (default: the kind's, :func:`.identify.identify`; none with ``unified``)."""
        lab._not_unified("identify")
        from .identify import identify
        return identify(lab, p, seed)

    def stability(self, lab: "ShakeTableLab", p, compensator=None, seed=None,
                  n_samples: int = 200, scheduler=None) -> dict:
        """``vlab stability`` (default: the kind's, :func:`.stability.stability`; none with ``unified``)."""
        lab._not_unified("stability")
        from .stability import stability
        return stability(lab, p, compensator, seed, n_samples, scheduler)

    def plan_demands(self, lab: "ShakeTableLab", p, ground: np.ndarray, dt: float):
        """``vlab plan`` demands (default: the kind's, :func:`.planning.plan_demands`; :func:`.unified.plan_demands`)."""
        if lab.unified:
            from .unified import plan_demands as unified_plan
            return unified_plan(lab, p, ground, dt)
        from .planning import plan_demands
        return plan_demands(lab, p, ground, dt)


def load_analysis(fail, value) -> SeedAnalysis:
    """The :class:`SeedAnalysis` that ``[lab] analysis = "MODULE:NAME"`` names (a new instance).

    Parameters
    ----------
    fail : callable
        ``fail(message) -> InputError`` naming the lab file.
    value : Any
        The key's value.
    """
    return _load(fail, value, SeedAnalysis)
