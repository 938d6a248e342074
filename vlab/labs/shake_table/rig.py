"""The table's rollers and the physics-step rule of a shake-table lab, as parameters.

Options any shake-table lab file may use (``docs/LAB_GUIDE.md``, Route 3):

``table.friction`` (``[table] friction``), N
    Coulomb friction of the rollers and the actuator's seals: the table
    joint's ``frictionloss`` in the MJCF (MuJoCo's dry-friction constraint:
    ``|f| ≤ F_c`` opposing the platform's velocity, sticking at rest).
``table.roller_damping`` (``[table] roller_damping``), N·s/m
    The rollers' viscous friction: the table joint's ``damping``.

Both default to what the specimen file says (``vlab describe`` shows those
values); a lab file's ``[table]`` value, or ``--set``, is written into the
file's table joint for every model the kind builds (realistic run,
commissioning, ``plan``), so the MJCF stays the one description of the rig.

``table.tvc_dp_gain`` (``[table] tvc_dp_gain``), V/N
    Manual three-variable control's differential-pressure feedback
    (``table.tvc_tuning = manual``; high-pass ``table.dp_highpass_hz``): the
    oil column damped by ΔP as well as, or instead of, the acceleration
    feedback ``table.tvc_ka``. 0 (the default): none.
``loop.physics_substeps`` (``[parameters.loop] physics_substeps``)
    The physics-step rule when ``loop.dt_physics_s`` is 0: ``N ≥ 1`` MuJoCo
    steps per control step (the step follows ``loop.rate_hz``), or 0 — the
    specimen file's own ``<option timestep>``. ``loop.dt_physics_s``, when set,
    wins.
"""

from __future__ import annotations

import mujoco

from vlab.params import Param, ParamSet

__all__ = ["ROLLER_KEYS", "rig_params", "apply_rollers", "physics_step", "manual_tvc"]

#: parameter → the table joint's attribute it writes
ROLLER_KEYS = {"table.friction": "frictionloss", "table.roller_damping": "damping"}


def _file_rollers(spec: mujoco.MjSpec, joint: str) -> dict:
    j = spec.joint(joint)
    return {"table.friction": float(j.frictionloss), "table.roller_damping": float(j.damping[0])}


def rig_params(cfg) -> tuple[Param, ...]:
    """``table.friction``, ``table.roller_damping`` (at the file's values), ``loop.physics_substeps``.

    Parameters
    ----------
    cfg : ShakeTableConfig
    """
    from vlab import mjcf
    file = _file_rollers(mjcf.load_spec(cfg.specimen_path), cfg.table["joint"])
    return (
        Param("table.friction", file["table.friction"], "N",
              "Coulomb friction of the table's rollers and actuator seals (the table joint's "
              "frictionloss; default: the specimen file's)", minimum=0.0),
        Param("table.roller_damping", file["table.roller_damping"], "N·s/m",
              "viscous friction of the table's rollers (the table joint's damping; default: the "
              "specimen file's)", minimum=0.0),
        Param("table.tvc_dp_gain", 0.0, "V/N", "manual TVC differential-pressure feedback "
              "(high-pass table.dp_highpass_hz; 0: the acceleration feedback alone damps the oil "
              "column)", minimum=0.0),
        Param("loop.physics_substeps", 0, "-",
              "MuJoCo steps per control step when loop.dt_physics_s = 0 (0: the specimen "
              "file's <option timestep>)", minimum=0, maximum=1000),
    )


def apply_rollers(cfg, p: ParamSet, spec: mujoco.MjSpec) -> None:
    """Write ``table.friction`` and ``table.roller_damping`` into the table joint, where given.

    A value is written when the lab file's ``[table]`` gives it or the run sets
    it (``--set``); otherwise the file's own stays (whatever ``specimen.file`` is).

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    spec : mujoco.MjSpec
        The specimen file, table joint still in it.
    """
    changed = p.changed()
    j = spec.joint(cfg.table["joint"])
    for key, attr in ROLLER_KEYS.items():
        if key in cfg.values or key in changed:
            if attr == "damping":
                j.damping[0] = p[key]
            else:
                j.frictionloss = p[key]


def manual_tvc(p: ParamSet, spec):
    """Manual TVC settings: the ``table.tvc_*`` values, with ``table.tvc_dp_gain`` when set.

    Parameters
    ----------
    p : ParamSet
    spec : HydraulicActuatorSpec
        The table actuator.
    """
    from vlab.loading.tvc import TVCSettings
    from vlab.loading.tvc_tuning import manual_settings
    if not p["table.tvc_dp_gain"]:
        return manual_settings(p, spec)
    return TVCSettings.from_actuator(
        spec, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        dp_gain=p["table.tvc_dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"],
        velocity_crossover_hz=p["table.tvc_velocity_crossover_hz"])


def physics_step(p: ParamSet, file_timestep: float) -> float:
    """The MuJoCo step of a realistic run, s (``loop.dt_physics_s``, ``loop.physics_substeps``).

    Parameters
    ----------
    p : ParamSet
    file_timestep : float
        The specimen file's ``<option timestep>``, s.
    """
    if p["loop.dt_physics_s"]:
        return float(p["loop.dt_physics_s"])
    n = int(p["loop.physics_substeps"])
    return 1.0 / p["loop.rate_hz"] / n if n else float(file_timestep)
