"""The computational half of jhu-4story.

The partition, the whole structure and the reference simulation.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.partition import ForceBasedPartition
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, shear_building
from vlab.params import ParamSet

from .loading import IdealTableForceLoading, PureDelayForceLoading, TableForceLoading
from .parameters import N_STOREYS, loop_steps
from .commissioning import design, force_plant_model, table_plant_model
from .specimen import physical_storey


def whole_structure(p: ParamSet) -> LinearStructure:
    """The 4-storey shear building of the whole structure.

    Storey 1 as the specimen file says (:func:`physical_storey`), storeys 2–4
    from the parameters (the computed substructure).

    Parameters
    ----------
    p : ParamSet
    """
    n = N_STOREYS
    m1, k1, c1 = physical_storey(p)
    m, k, c = p["structure.storey_mass"], p["structure.storey_stiffness"], p["structure.storey_damping"]
    return shear_building([m1] + [m] * (n - 1), [k1] + [k] * (n - 1), [c1] + [c] * (n - 1))


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and integrator of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Target ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator or dict
        Force-channel compensator, or ``{"force": …, "table": …}`` (ignored with
        ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
        ``info`` holds the design figures for the report.
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    n_c = N_STOREYS - 1
    comp = shear_building([p["structure.storey_mass"]] * n_c, [p["structure.storey_stiffness"]] * n_c,
                          [p["structure.storey_damping"]] * n_c)
    integrator = make_integrator(p["substructure.integrator"], comp.M, comp.C, comp.K, dt)
    partition = ForceBasedPartition(comp, integrator, p["structure.storey_stiffness"],
                                    p["structure.storey_damping"], ground_acc)
    info: dict = {}
    if ideal:
        loading = IdealTableForceLoading(p, ground_acc, n_steps)
    elif p["force.model"] == "pure-delay":
        loading = PureDelayForceLoading(p, ground_acc, n_steps, 1e-3 * p["force.delay_ms"])
        info = {"loading_model": {"kind": "pure-delay", "force_delay_ms": p["force.delay_ms"]}}
    else:
        comps = compensator if isinstance(compensator, dict) else {"force": compensator}
        force_comp = comps.get("force") or Compensator()
        table_comp = comps.get("table")
        dsg, _ = design(p)
        plant = force_plant_model(p, dsg)
        force_comp.reset(plant)
        if table_comp is not None:
            table_comp.reset(table_plant_model(p))
        loading = TableForceLoading(p, ground_acc, force_comp, dsg, n_steps, rng, table_comp)
        info = {"force_loop": {"gain_margin_db": round(dsg.gain_margin_db, 2),
                               "phase_margin_deg": round(dsg.phase_margin_deg, 1),
                               "crossover_hz": round(dsg.crossover_hz, 2),
                               "predicted_delay_ms": round(plant.delay_s * 1e3, 2),
                               "plant_fit_error_pct": round(dsg.plant_fit_error_pct, 1),
                               "decoupling_fit_error_pct": round(dsg.decoupling_fit_error_pct, 1)},
                "table_control": loading.table_control}
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid, reference and target-motion reference floors.

    Hybrid: floor 1 measured, floors 2–4 computed; displacements relative to the
    shake table (the structure's base), absolute accelerations measured (floor 1)
    or the computed relative acceleration plus the measured base acceleration.
    ``reference``: the whole structure driven by the acceleration the table
    actually produced (exact linear response); ``reference_target``: driven by
    the target motion ``ground_acc`` (samples at t = 0 … the last step).
    """
    d1 = record["floor1.disp_measured"]
    a_base = record["interface.base_acc"]
    record.add("hybrid.floor1.disp", d1)
    record.add("hybrid.floor1.abs_acc", record["floor1.acc_measured"])
    for f in range(2, N_STOREYS + 1):
        record.add(f"hybrid.floor{f}.disp", d1 + record[f"comp.floor{f}.rel_disp"])
        record.add(f"hybrid.floor{f}.abs_acc", a_base + record[f"comp.floor{f}.rel_acc"])
    whole = whole_structure(p)
    dt, _ = loop_steps(p)
    achieved = np.concatenate([[0.0], record["table.acc_true"]])  # the table starts at rest
    for prefix, acc in (("reference", achieved), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(N_STOREYS):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])
