"""Commissioning a shake-table lab's table: identify it with the specimen on, tune its TVC.

The experiment is :func:`vlab.loading.table_commissioning.identification_run`
on the lab's rig: the table under its PID servo at a low commissioning gain,
periodic valve noise, the force actuator (with ``[[channel]]``) holding near
zero force, every sensor with its noise; :func:`vlab.loading.tvc_tuning.tune`
chooses the gains on the FRF it gives.

The result is deterministic for given parameters and lab file (the noise is
seeded), so it is cached in the process and on disk (:mod:`vlab.cache`); the
controller's own parameters (``table.control``, ``table.tvc_*``) are not part
of the key.
"""

from __future__ import annotations

import functools
import hashlib

from vlab.cache import cached_design
from vlab.loading import table_commissioning
from vlab.loading.tvc import TVCSettings
from vlab.loading.tvc_tuning import TVCTuning, TableFRF
from vlab.params import ParamSet
from vlab.specimen import Specimen

from .specimen import actuator_specs, build_physical, integrator_name, sensors

__all__ = ["identify_table", "table_control", "identification_run"]


def identification_run(lab, p: ParamSet) -> TableFRF:
    """The commissioning experiment on the lab's rig (module docstring); the table's FRF.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    from .loading import table_servo_settings
    cfg = lab.cfg
    dt, dtp = lab.loop_steps(p)
    spec = build_physical(cfg, p)
    sp = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    specs = actuator_specs(cfg, p)
    hold = (cfg.channel["actuator"], specs[1]) if cfg.channel is not None else None
    return table_commissioning.identification_run(sp, sensors(cfg, p, False), specs[0],
                                                  table_servo_settings(p), dt, hold)


def _key(lab, p: ParamSet) -> tuple:
    text = hashlib.sha256(lab.path.read_bytes()).hexdigest() if lab.path.exists() else ""
    return (str(lab.path), text) + table_commissioning.hardware_key(p)


@functools.lru_cache(maxsize=8)
def _identified(lab, key: tuple) -> TableFRF:
    p = ParamSet(lab.PARAMS, dict(key[2:]))
    return cached_design("shake-table-table-frf", key[2:] + (key[:2],),
                         lambda: identification_run(lab, p))


def identify_table(lab, p: ParamSet) -> TableFRF:
    """The table's FRF with the specimen on, identified at commissioning (cached).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    With a loop-shaping force channel: the table FRF of its commissioning
    (:func:`.loop_shaping.design`).
    """
    from . import loop_shaping
    if loop_shaping.is_loop_shaping(lab, p):
        return loop_shaping.design(lab, p)[1][3]
    return _identified(lab, _key(lab, p))


def table_control(lab, p: ParamSet) -> tuple[TVCSettings | None, dict]:
    """The table controller's settings and the report's ``table_control`` entry
    (:func:`vlab.loading.table_commissioning.table_control`; auto: tuned on
    :func:`identify_table`).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    With a loop-shaping force channel: tuned on its commissioning's table FRF
    (:func:`.loop_shaping.table_control`).
    """
    from . import loop_shaping
    if loop_shaping.is_loop_shaping(lab, p):
        return loop_shaping.table_control(lab, p)
    from .rig import manual_tvc
    spec = actuator_specs(lab.cfg, p)[0]
    return table_commissioning.table_control(
        p, spec,
        lambda: _tuned(lab, _key(lab, p), float(p["table.tvc_band_hz"]),
                       float(p["table.tvc_velocity_crossover_hz"])),
        manual=lambda: manual_tvc(p, spec))


@functools.lru_cache(maxsize=8)
def _tuned(lab, key: tuple, band_top: float, crossover_hz: float) -> TVCTuning:
    return table_commissioning.tuned(_identified(lab, key), (0.5, band_top), crossover_hz)
