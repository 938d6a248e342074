"""vrths-benchmark before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands"]


def plan_demands(p, ground: np.ndarray, dt: float):
    """vrths-benchmark's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`)."""
    from vlab.hybrid.reference import simulate_linear
    from vlab.labs import vrths_benchmark as vb
    x, v, a_abs = simulate_linear(vb.whole_structure(p), ground, dt)
    nom = vb.nominal_plant(p)
    i = vb.DOF
    a_rel = a_abs[:, i] - ground
    f = nom.m_e * a_rel + nom.c_e * v[:, i] + nom.k_e * x[:, i]
    (spec,) = vb.actuator_specs(p)
    ch = vb.ACTUATORS[0]

    def demands(scale: float) -> list[Demand]:
        return actuator_demands(ch, spec, scale * x[:, i], scale * v[:, i], scale * f)
    return demands, False
