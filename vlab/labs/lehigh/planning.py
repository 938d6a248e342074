"""The Lehigh labs before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands"]


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """The Lehigh lab ``lab``'s demands for ``vlab plan``: actuators and storey drifts.

    The reference simulation with the MR dampers and their law is nonlinear:
    one simulation a scale.
    """
    from vlab.labs.lehigh import N_DBF_FLOORS, simulate_reference
    ug = lab.applied_ground(p, ground, dt)       # the lab's explicit --set factors, if any
    nf, nd = lab.case.n_floors, lab.n_dampers
    idx = list(range(N_DBF_FLOORS)) + [nf + j for j in range(nd)]
    m, c, k = lab.dbf_matrices(p)
    gamma = lab.whole(p).gamma[idx][:N_DBF_FLOORS]
    specs = lab.actuator_specs(p)
    limit = p["limits.drift"]

    def demands(scale: float) -> list[Demand]:
        ref = simulate_reference(lab, p, scale * ug, dt, lab.damper_law(p), p["reference.substeps"])
        x, v = ref["x"][:, idx], ref["v"][:, idx]
        a = np.gradient(v, dt, axis=0)
        # the force each actuator pushes on its DBF floor: inertia, frame and bracing
        # restoring and damping forces, and the dampers' reactions on the floor below
        force = (a @ m.T + v @ c.T + x @ k.T)[:, :N_DBF_FLOORS] + ref["damper_force"] @ gamma.T
        out = []
        for i, (ch, spec) in enumerate(zip(lab.ACTUATORS, specs)):
            out += actuator_demands(ch, spec, x[:, i], v[:, i], force[:, i])
        floors = np.column_stack([np.zeros(len(x)), x[:, :N_DBF_FLOORS]])
        drift = np.abs(np.diff(floors, axis=1))
        out += [Demand(f"storey{i + 1}.drift", drift[:, i], limit, "m") for i in range(N_DBF_FLOORS)]
        return out
    return demands, True
