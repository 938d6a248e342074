"""Commissioning berkeley-insulator.

The bare table identified for the compensators, and the lab's feed-forward error
compensator.
"""

from __future__ import annotations

import functools

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.controllers.feedforward_error import FeedforwardError
from vlab.params import ParamSet

from .parameters import PARAMS, loop_steps
from .loading import _BARE_KEYS, bare_table_simulate


@functools.lru_cache(maxsize=8)
def _table_identification(items: tuple):
    from scipy import signal

    from vlab.identification import identify
    from vlab.loading.table import displacement_reference
    p = ParamSet(PARAMS, dict(items))
    dt, _ = loop_steps(p)
    n = int(round(16.384 / dt))
    rng = np.random.default_rng(7)
    b, a = signal.butter(4, [0.3, min(40.0, 0.4 / dt)], btype="band", fs=1 / dt)
    acc = signal.lfilter(b, a, rng.standard_normal(n))
    acc *= 1.5 / np.std(acc)                       # ≈ 0.15 g RMS: well inside the stroke
    cmd, _, _ = displacement_reference(acc, dt, 0.3)
    res = identify(cmd, lambda u: bare_table_simulate(p, u), dt, n_den=2, delay=True,
                   fmin=0.5, fmax=30.0, nperseg=int(round(4.096 / dt)))
    return res.model.tf, float(res.equivalent_delay_s)


def table_plant_model(p: ParamSet, with_model: bool = True) -> PlantModel:
    """What the table channel's compensator is given.

    ``simulate`` runs the bare table (:func:`bare_table_simulate`); with
    ``with_model`` also a model identified on the bare table under the
    chosen controller (band-limited random motion, ≈ 0.15 g RMS, 0.3–40 Hz):
    ``tf`` the two-pole rational part of a two-pole-plus-delay fit and
    ``delay_s`` the equivalent (phase-slope) delay over 0.5–30 Hz (cached per
    table parameters).

    Parameters
    ----------
    p : ParamSet
    with_model : bool, optional
        Identify ``tf`` and ``delay_s`` (≈ 1 s); the feed-forward error
        compensator needs only ``simulate``.

    Returns
    -------
    PlantModel
    """
    dt, _ = loop_steps(p)
    tf, delay = None, 0.0
    if with_model:
        items = tuple(sorted((k, v) for k, v in p.values.items() if k.startswith(_BARE_KEYS)))
        tf, delay = _table_identification(items)
    return PlantModel(dt=dt, tf=tf, delay_s=delay, simulate=lambda cmd: bare_table_simulate(p, cmd))


class TableFeedforwardError(FeedforwardError):
    """Seed 003's feed-forward error compensation, identified on the bare 1.22 m table.

    :class:`~vlab.controllers.feedforward_error.FeedforwardError` with defaults
    for this table: identification commands up to 0.6 m/s (the RTHS's table
    velocities with margin; the actuator's capacity is 0.889 m/s) in the
    0.5–10 Hz band, 6 s each; ``plant.simulate`` runs the bare table
    (:func:`bare_table_simulate`).

    Parameters
    ----------
    v_max : float, optional
        Peak velocity of the identification commands, m/s.
    levels : sequence of float, optional
        Peak velocities of the runs as fractions of ``v_max``.
    band_hz : (float, float), optional
        Band of the identification commands, Hz.
    duration_s : float, optional
        Length of each run, s.
    n_bins : int, optional
        Velocity bins of the lookup table.
    degree : int or None, optional
        Odd polynomial instead of the lookup table.
    seed : int, optional
        Seed of the identification commands.
    """

    name = "feedforward-error"
    summary = ("seed 003: tracking error identified against velocity on the bare table, "
               "added to the command (Elkhoraibi & Mosalam 2007)")

    def __init__(self, v_max: float = 0.6, levels=(0.25, 0.5, 1.0), band_hz=(0.5, 10.0),
                 duration_s: float = 6.0, n_bins: int = 20, degree=None, seed: int = 0):
        super().__init__(v_max=v_max, levels=levels, band_hz=band_hz, duration_s=duration_s,
                         n_bins=n_bins, degree=degree, seed=seed)
