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

    def identify(self, lab: "ShakeTableLab", p, seed=None) -> dict:
        """``vlab identify`` (default: the kind's, :func:`.identify.identify`)."""
        from .identify import identify
        return identify(lab, p, seed)

    def stability(self, lab: "ShakeTableLab", p, compensator=None, seed=None,
                  n_samples: int = 200, scheduler=None) -> dict:
        """``vlab stability`` (default: the kind's, :func:`.stability.stability`)."""
        from .stability import stability
        return stability(lab, p, compensator, seed, n_samples, scheduler)

    def plan_demands(self, lab: "ShakeTableLab", p, ground: np.ndarray, dt: float):
        """``vlab plan`` demands (default: the kind's, :func:`.planning.plan_demands`)."""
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
