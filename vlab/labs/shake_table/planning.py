"""A shake-table lab before lab time: the demands ``vlab plan`` predicts from the reference.

From the exact whole-structure response on the motion (no loading-system
dynamics): the table's displacement target (the drift-free reference of the
ground, plus the computed support's top when there is one), its velocity,
and the force its actuator must deliver — the rigid mass on the table times
the table's acceleration, the rollers' damping times its velocity, their
Coulomb friction ``F_c·sign(v)`` (``table.friction``: not proportional to the
motion's scale), the specimen's base shear ``1ᵀM_s ẍ_abs`` and, for ``force``, minus the force
actuator's push (it reacts on the ground, not on the table). The force
actuator's target is the first computed storey's restoring force; its piston
follows the top physical floor's absolute position. Stroke, velocity, force
and oil flow of each actuator: :func:`vlab.demand_plan.actuator_demands`.
"""

from __future__ import annotations

import numpy as np

from vlab.demand_plan import Demand, actuator_demands
from vlab.hybrid.reference import simulate_linear
from vlab.loading.table import displacement_reference

from .partitions import whole_structure
from .specimen import actuator_specs, build_physical, linear_specimen, rigid_masses

__all__ = ["plan_demands"]


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """Demand histories of the table (and force actuator) for ``vlab plan``.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    ground : ndarray
        The applied ground acceleration at the loop rate, m/s².
    dt : float
        Control step, s.

    Returns
    -------
    demands : callable
        ``demands(scale) -> list of Demand``.
    nonlinear : bool
        False: the response is proportional to the motion.
    """
    cfg = lab.cfg
    mck = linear_specimen(cfg, p)
    on_table, base = rigid_masses(cfg, p)
    whole = whole_structure(cfg, mck, base)
    x, v, a_abs = simulate_linear(whole, ground, dt)
    xg, vg, ag = displacement_reference(ground, dt, p["table.highpass_hz"])
    n_p = len(cfg.joints)
    sub = cfg.substructure
    spec_dofs = slice(whole.n_dof - n_p, whole.n_dof) if cfg.partition == "table" else slice(0, n_p)
    if cfg.partition == "table" and sub is not None:
        xt, vt = xg + x[:, cfg.dof], vg + v[:, cfg.dof]
        at = np.gradient(vt, dt)
    else:
        xt, vt, at = xg, vg, ag
    model = build_physical(cfg, p).compile()
    dof = model.joint(cfg.table["joint"]).dofadr[0]
    c_roll, f_dry = float(model.dof_damping[dof]), float(model.dof_frictionloss[dof])
    dry = f_dry * np.sign(vt)                          # the rollers' Coulomb friction
    shear = a_abs[:, spec_dofs] @ mck[0].sum(axis=0)   # 1ᵀ M_s ẍ_abs (M_s symmetric)
    f_table = on_table * at + c_roll * vt + shear
    specs = actuator_specs(cfg, p)
    f_force = None
    if cfg.partition == "force":
        top = n_p - 1
        k1, c1 = float(cfg.storey_k[0]), float(cfg.storey_c[0])
        f_force = k1 * (x[:, top + 1] - x[:, top]) + c1 * (v[:, top + 1] - v[:, top])
        f_table = f_table - f_force
        x_f, v_f = xt + x[:, top], vt + v[:, top]

    def demands(scale: float) -> list[Demand]:
        out = actuator_demands("table", specs[0], scale * xt, scale * vt,
                               scale * f_table + (dry if scale > 0 else -dry))
        if f_force is not None:
            out += actuator_demands(lab.force_channel, specs[1], scale * x_f, scale * v_f,
                                    scale * f_force)
        return out
    return demands, False
