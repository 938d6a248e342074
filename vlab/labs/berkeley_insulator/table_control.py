"""berkeley-insulator's table controller: the PID servo, or TVC tuned at commissioning.

``table.control = pid`` (the seed's set-up): PID on the LVDT with ΔP
stabilisation. ``tvc``: three-variable control, with ``table.tvc_tuning =
manual`` (the default) the ``table.tvc_*`` values (with the lab's own ΔP
feedback ``table.tvc_dp_gain``), or with ``auto`` tuned on the table FRF
identified with the insulator on (:func:`vlab.loading.table_commissioning.
identification_run`: the table under 0.3·kp with periodic valve noise;
:func:`vlab.loading.tvc_tuning.tune`).

Manual is the default because auto does worse here (default motion, 20 s):
13.6 % RMS table acceleration error over the band against 2.8 % with the
manual gains. The rollers' 1 kN Coulomb friction makes the commissioning's
small-signal FRF unlike the table in the test: on that FRF even the manual
gains predict 14 % and a peak sensitivity of 6.9, yet run at 2.8 %.
"""

from __future__ import annotations

import functools
from typing import Optional

from vlab.cache import cached_design
from vlab.loading import table_commissioning
from vlab.loading.servo import TableServoSettings
from vlab.loading.tvc import TVCSettings
from vlab.loading.tvc_tuning import TableFRF, tuning_band
from vlab.params import ParamSet
from vlab.specimen import Specimen

from .parameters import PARAMS, actuator_specs, loop_steps
from .specimen import build_physical, sensors

__all__ = ["table_servo_settings", "tvc_settings", "identify_table", "table_control", "table_tvc"]


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """Gains of the displacement (PID) table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TableServoSettings
    """
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def tvc_settings(p: ParamSet) -> TVCSettings:
    """Gains of the three-variable table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TVCSettings
    """
    (act,) = actuator_specs(p)
    return TVCSettings.from_actuator(
        act, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        dp_gain=p["table.tvc_dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"],
        velocity_crossover_hz=p["table.tvc_velocity_crossover_hz"])


@functools.lru_cache(maxsize=8)
def _table_frf(items: tuple) -> TableFRF:
    p = ParamSet(PARAMS, dict(items))

    def run() -> TableFRF:
        dt, dtp = loop_steps(p)
        (spec,) = actuator_specs(p)
        return table_commissioning.identification_run(
            Specimen(build_physical(p, specimen=True), dt, dtp), sensors(p, False, True), spec,
            table_servo_settings(p), dt)
    return cached_design("berkeley-insulator-table-frf", items, run)


def identify_table(p: ParamSet) -> TableFRF:
    """The table's FRF (valve V → LVDT, accelerometer) with the insulator on, at commissioning.

    Deterministic (seeded), cached in the process and on disk; the
    controller's own parameters are not part of the key.
    """
    return _table_frf(table_commissioning.hardware_key(p))


@functools.lru_cache(maxsize=8)
def _table_control(items: tuple):
    p = ParamSet(PARAMS, dict(items))
    (spec,) = actuator_specs(p)
    return table_commissioning.table_control(
        p, spec,
        lambda: table_commissioning.tuned(identify_table(p), tuning_band(p),
                                          p["table.tvc_velocity_crossover_hz"]),
        manual=lambda: tvc_settings(p))


def table_control(p: ParamSet) -> tuple[Optional[TVCSettings], dict]:
    """The table controller's TVC settings (None under PID) and the report's ``table_control``."""
    return _table_control(tuple(sorted(p.values.items())))


def table_tvc(p: ParamSet) -> TVCSettings:
    """The TVC settings the table runs with ``table.control = tvc`` (auto or manual)."""
    return table_control(p)[0]
