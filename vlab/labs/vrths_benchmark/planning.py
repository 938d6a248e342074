"""vrths-benchmark before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "PLAN_ASSUMPTIONS", "IDENTIFY_ASSUMPTIONS", "STABILITY_ASSUMPTIONS"]

PLAN_ASSUMPTIONS = ("the reference simulation (the 3-DOF frame with the nominal specimen, "
                    "linear) with an ideal actuator along it: the actuator's force is the "
                    "nominal plant's m_e a + c_e v + k_e x at DOF 1; the drawn plant of --seed "
                    "is not used")
IDENTIFY_ASSUMPTIONS = ("the benchmark plant on the virtual set-up (its second-order servo-valve, "
                        "the MuJoCo oil column and specimen), the nominal plant without --seed "
                        "(the drawn one with it), no compensator; band-limited noise on the "
                        "command, H1 of command -> LVDT, an all-pole fit")
STABILITY_ASSUMPTIONS = ("linear partition: the numerical 3-DOF frame against the specimen's "
                         "m_e s^2 + c_e s + k_e at DOF 1 through one pure delay (nominal or drawn "
                         "plant); the expected delay measured on the virtual set-up with the "
                         "chosen compensator; Monte Carlo over the published uncertainty of "
                         "a3, beta1, beta2, k_e")


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """vrths-benchmark's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`)."""
    from vlab.hybrid.reference import simulate_linear
    from .parameters import ACTUATORS, DOF
    from .plant import nominal_plant
    from .structure import whole_structure
    x, v, a_abs = simulate_linear(whole_structure(p), ground, dt)
    nom = nominal_plant(p, lab)
    i = DOF
    a_rel = a_abs[:, i] - ground
    f = nom.m_e * a_rel + nom.c_e * v[:, i] + nom.k_e * x[:, i]
    (spec,) = lab.actuator_specs(p)
    ch = ACTUATORS[0]

    def demands(scale: float) -> list[Demand]:
        return actuator_demands(ch, spec, scale * x[:, i], scale * v[:, i], scale * f)
    return demands, False
