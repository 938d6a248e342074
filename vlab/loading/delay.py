"""A pure delay's read-out: a history sampled at the loop's steps, read at a fractional step.

The pure-delay loading systems (``*.model = pure-delay``) store each target at
the step it is due and impose the one due ``τ`` earlier: at step ``j = n + 1 −
τ/Δt`` (fractional), linearly interpolated; before the first step the rig is
at rest (0).
"""

from __future__ import annotations

import math

import numpy as np

from vlab.jit import njit

__all__ = ["delayed", "delayed_row"]


def delayed(history: np.ndarray, j: float, col: int = 0) -> float:
    """``history`` (steps × columns, or steps) at the fractional step ``j``; 0 before step 0.

    Parameters
    ----------
    history : ndarray
        The stored values, row ``i`` the value due at step ``i``.
    j : float
        The step to read (``n + 1 − τ/Δt``); beyond the last row, the last row.
    col : int
        The column of a 2-D history.
    """
    if j <= 0.0:
        return 0.0
    i = int(math.floor(j))
    w = j - i
    k = min(i + 1, len(history) - 1)
    if history.ndim == 1:
        return (1.0 - w) * history[i] + w * history[k]
    return (1.0 - w) * history[i, col] + w * history[k, col]


@njit
def delayed_row(history, j: float, col: int) -> float:
    """:func:`delayed` of a 2-D history as a kernel (the compiled pure-delay blocks): column ``col`` at step ``j``."""
    if j <= 0.0:
        return 0.0
    i = int(math.floor(j))
    w = j - i
    k = min(i + 1, history.shape[0] - 1)
    return (1.0 - w) * history[i, col] + w * history[k, col]
