"""berkeley-insulator before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands"]


def plan_demands(p, ground: np.ndarray, dt: float):
    """berkeley-insulator's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`)."""
    from vlab.labs import berkeley_insulator as bi
    from vlab.loading.table import displacement_reference
    lin = bi.linear_reference(p, ground)
    u = lin["support.disp"]
    xg, vg, _ = displacement_reference(ground, dt, p["table.highpass_hz"])
    xt = xg + u                                   # the table's target: ground + support top
    vt = np.gradient(xt, dt)
    at = np.gradient(vt, dt)
    # platform inertia, roller damping, the insulator's base force on the table (+ Coulomb)
    f_lin = p["table.platform_mass"] * at + p["table.roller_damping"] * vt - lin["insulator.base_force"]
    strain = np.abs(lin["insulator.base_strain"])
    (spec,) = bi.actuator_specs(p)

    def demands(scale: float) -> list[Demand]:
        f = scale * f_lin + p["table.friction"] * np.sign(vt)
        return (actuator_demands("table", spec, scale * xt, scale * vt, f)
                + [Demand("insulator.base_strain", scale * strain,
                          p["insulator.failure_strain"], "-")])
    return demands, False
