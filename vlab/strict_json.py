"""Strict JSON: every JSON document vlab writes or prints (RFC 8259, no ``NaN``/``Infinity``).

Python's :mod:`json` writes ``Infinity`` and ``NaN`` for non-finite floats,
which JSON does not have (a browser's ``JSON.parse``, ``jq`` and most
readers reject them). :func:`plain` turns a result into JSON's types — a
non-finite number becomes ``null`` (the document says what ``null`` means
next to it, e.g. ``stable_for_any_delay`` beside a ``critical_delay_ms`` of
``null``), NumPy scalars and arrays become numbers and lists, tuples lists —
and :func:`dumps` / :func:`dump` write it with ``allow_nan=False``, so a
value that slipped through is an error, not an invalid file.
"""

from __future__ import annotations

import json
import math
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["plain", "dumps", "dump"]


def plain(obj: Any) -> Any:
    """``obj`` in JSON's types: non-finite floats ``None``, NumPy values Python's, paths str.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numbers, strings, booleans, None, NumPy
        scalars or arrays, paths; anything else is left for ``default``.
    """
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [plain(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, PurePath):
        return str(obj)
    return obj


def dumps(obj: Any, **kwargs) -> str:
    """``json.dumps`` of :func:`plain` ``(obj)`` with ``allow_nan=False``.

    Parameters
    ----------
    obj : object
    **kwargs
        Passed to :func:`json.dumps` (``indent``, ``default`` …).
    """
    return json.dumps(plain(obj), allow_nan=False, **kwargs)


def dump(obj: Any, fh, **kwargs) -> None:
    """``json.dump`` of :func:`plain` ``(obj)`` to the open text file ``fh``, ``allow_nan=False``.

    Parameters
    ----------
    obj : object
    fh : file object
    **kwargs
        Passed to :func:`json.dump`.
    """
    json.dump(plain(obj), fh, allow_nan=False, **kwargs)
