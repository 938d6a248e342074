"""The compensators by name: what ``--compensator NAME`` may choose.

>>> comp = make_compensator("polynomial", order=2)
>>> comp.name
'polynomial'
"""

from __future__ import annotations

import inspect

from vlab.controllers.ats import AdaptiveTimeSeries
from vlab.controllers.base import Compensator
from vlab.controllers.feedforward_error import FeedforwardError
from vlab.controllers.inverse import AdaptiveInverseCompensation, InverseCompensation
from vlab.controllers.model_based import ModelBased
from vlab.controllers.polynomial import PolynomialExtrapolation
from vlab.controllers.smith import SmithPredictor
from vlab.errors import InputError

__all__ = ["COMPENSATORS", "make_compensator", "compensator_parameters"]

#: Compensator classes by their ``name`` (the ``--compensator`` value).
COMPENSATORS: dict[str, type] = {
    cls.name: cls
    for cls in (Compensator, PolynomialExtrapolation, InverseCompensation,
                AdaptiveInverseCompensation, AdaptiveTimeSeries, ModelBased, SmithPredictor,
                FeedforwardError)
}


def compensator_parameters(name: str) -> dict[str, object]:
    """Constructor keywords of a compensator and their defaults.

    Parameters
    ----------
    name : str
        A key of :data:`COMPENSATORS`.

    Returns
    -------
    dict
        Keyword → default value, in the constructor's order.

    Raises
    ------
    InputError
        For an unknown name.
    """
    cls = _lookup(name)
    if cls.__init__ is object.__init__:
        return {}
    sig = inspect.signature(cls.__init__)
    return {p.name: p.default for p in sig.parameters.values()
            if p.name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def _lookup(name: str) -> type:
    try:
        return COMPENSATORS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown compensator {name!r}; valid names: "
                         + ", ".join(COMPENSATORS)) from None


def make_compensator(name: str, **params) -> Compensator:
    """Build a compensator by name with keyword parameters.

    Parameters
    ----------
    name : str
        A key of :data:`COMPENSATORS` (``none``, ``polynomial``, ``inverse``,
        ``adaptive-inverse``, ``ats``, ``model-based``, ``smith``,
        ``feedforward-error``).
    **params
        Constructor keywords of that compensator.

    Returns
    -------
    Compensator
        The new compensator (call its ``reset`` before a run).

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones) or an unknown
        keyword (the message names it and lists the accepted ones).
    """
    cls = _lookup(name)
    accepted = compensator_parameters(name)
    unknown = [k for k in params if k not in accepted]
    if unknown:
        listing = ", ".join(accepted) if accepted else "none"
        raise InputError(f"compensator {name!r}: unknown parameter "
                         + ", ".join(repr(k) for k in unknown)
                         + f"; accepted: {listing}")
    return cls(**params)
