"""Ground motions: records, readers, synthetic generators and response spectra.

The one entry point the rest of vlab needs is :func:`load_motion`, which turns
the command line's ``--motion SPEC`` into a :class:`Motion` (acceleration in
m/s², sample ``k`` at ``t = k·dt``). Accepted forms of SPEC:

* ``path/to/record.AT2`` — a PEER acceleration file (NGA-West2 or older
  layouts, values in g), see :func:`read_at2`;
* ``path/to/record.csv`` or ``.txt`` — two columns, time (s) and
  acceleration (g), see :func:`read_csv`;
* ``synthetic:NAME[?key=value&...]`` — a generated motion, NAME one of
  kanai-tajimi, clough-penzien, white-noise, ieee693, see
  :func:`parse_synthetic`;
* ``fema-p695:NAME`` — a FEMA P695 record through the optional
  ``fema-p695`` package, see :func:`load_fema_p695`.
"""

from __future__ import annotations

import os

from vlab.errors import InputError
from vlab.motion.fema import fema_p695_names, load_fema_p695
from vlab.motion.readers import read_at2, read_csv
from vlab.motion.record import G, Motion
from vlab.motion.spectrum import ieee693_rrs, response_spectrum
from vlab.motion.synthetic import (SYNTHETIC_NAMES, band_limited_white_noise, clough_penzien,
                                   ieee693, kanai_tajimi, parse_synthetic)

__all__ = [
    "G",
    "Motion",
    "MOTION_FORMS",
    "load_motion",
    "read_at2",
    "read_csv",
    "parse_synthetic",
    "kanai_tajimi",
    "clough_penzien",
    "band_limited_white_noise",
    "ieee693",
    "SYNTHETIC_NAMES",
    "response_spectrum",
    "ieee693_rrs",
    "load_fema_p695",
    "fema_p695_names",
]

#: The accepted forms of a ``--motion`` spec, for help texts and error messages.
MOTION_FORMS = (
    "a PEER file PATH.AT2",
    "a two-column CSV PATH.csv or PATH.txt (time s, acceleration g)",
    f"synthetic:NAME[?key=value&...] with NAME one of {', '.join(SYNTHETIC_NAMES)}",
    "fema-p695:NAME (e.g. fema-p695:LANDERS/YER270)",
)


def load_motion(spec: str, seed: int | None = None) -> Motion:
    """The ground motion named by a ``--motion`` spec.

    Parameters
    ----------
    spec : str
        A path ending in ``.AT2`` (any case), a path ending in ``.csv`` or
        ``.txt``, ``synthetic:NAME[?key=value&...]`` or ``fema-p695:NAME``.
    seed : int or None
        Seed for a synthetic motion (a ``seed`` key in the spec wins); None
        means 0. Ignored for recorded motions.

    Returns
    -------
    Motion
        The record, acceleration in m/s².

    Raises
    ------
    InputError
        For a spec of none of these forms (the message lists them) and every
        problem the reader or generator finds.
    """
    text = str(spec).strip() if spec is not None else ""
    low = text.lower()
    if low.startswith("synthetic:"):
        return parse_synthetic(text, seed)
    if low.startswith("fema-p695:"):
        return load_fema_p695(text[len("fema-p695:"):])
    if low.endswith(".at2"):
        return read_at2(os.path.expanduser(text))
    if low.endswith((".csv", ".txt")):
        return read_csv(os.path.expanduser(text))
    raise InputError(f"motion {spec!r}: not a known form; expected {'; '.join(MOTION_FORMS)}")
