"""The computational half of ub-3story.

The unified partition (mass and load splitting), the whole structure, the test motion
and the outputs.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.cross_compensation import CrossCompensation
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.hybrid.unified import (LoadSplit, ThreeWayPartition, UnifiedPartition,
                                 partition_shear_building, reduce_top)
from vlab.loading.table import displacement_reference
from vlab.params import ParamSet

from .loading import ideal_loading, pure_delay_loading, table_actuator_loading
from .parameters import N_BASE, loop_steps, n_floors
from .commissioning import actuator_plant, channel_delays, model_delays, table_control
from .specimen import built_mass, experimental_storey


def split(p: ParamSet) -> LoadSplit:
    """The mass and load splitting of the run."""
    return LoadSplit(p["alpha_m"], p["alpha_l"], p["alpha_p"])


def three_way(p: ParamSet) -> ThreeWayPartition:
    """The whole structure split into base storey, experimental storey 2 and the top."""
    n = n_floors(p)
    return partition_shear_building([p["structure.storey_mass"]] * n,
                                    [p["structure.storey_stiffness"]] * n,
                                    [p["structure.storey_damping"]] * n, N_BASE + 1)


def whole_structure(p: ParamSet) -> LinearStructure:
    """The whole shear building (the reference), its storey 2 as built in the specimen file.

    Parameters
    ----------
    p : ParamSet
    """
    n = n_floors(p)
    k, c = [p["structure.storey_stiffness"]] * n, [p["structure.storey_damping"]] * n
    k[N_BASE], c[N_BASE] = experimental_storey(p)
    return partition_shear_building([p["structure.storey_mass"]] * n, k, c, N_BASE + 1).whole


def top_model(p: ParamSet):
    """The top substructure as integrated (:func:`vlab.hybrid.unified.reduce_top`)."""
    kind = p["structure.top_model"]
    top = three_way(p).top
    n_keep = None if kind == "full" else min(int(p["structure.top_reduced_dofs"]), top.n_dof)
    return reduce_top(top, kind, n_keep)


def test_motion(p: ParamSet, ground_acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground motion of the test: the record as a table of finite stroke can reproduce it.

    The record high-passed (zero phase) at ``table.highpass_hz``, with its
    drift-free displacement and velocity
    (:func:`vlab.loading.table.displacement_reference`). The computed base
    and the reference both use this acceleration; ``reference_target`` keeps
    the raw record, so the report shows what the high-pass changes.

    Returns
    -------
    (disp, vel, acc) : tuple of ndarray
        m, m/s, m/s² at the loop steps.
    """
    dt, _ = loop_steps(p)
    return displacement_reference(np.asarray(ground_acc, float), dt, p["table.highpass_hz"])


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator: Compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and design figures of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator
        Actuator-channel compensator (ignored with ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    parts = three_way(p)
    top = top_model(p)
    sp = split(p)
    integ = p["substructure.integrator"]
    top_int = make_integrator(integ, top.structure.M, top.structure.C, top.structure.K, dt)
    base_int = make_integrator(integ, parts.base.M, parts.base.C, parts.base.K, dt)
    u_g, _, a_g = test_motion(p, ground_acc)
    partition = UnifiedPartition(sp, parts.mass, top, top_int, a_g, base=parts.base,
                                 base_integrator=base_int, ground_disp=u_g,
                                 force_extrapolation=int(p["unified.force_extrapolation"]),
                                 virtual_inertia=p["unified.virtual_inertia"],
                                 top_coupling=p["unified.top_coupling"],
                                 history_window=int(p["unified.history_window"]))
    m_p, m_v = sp.masses(parts.mass)
    info = {"unified": {"alpha_m": sp.alpha_m, "alpha_l": sp.alpha_l, "alpha_p": sp.alpha_p,
                        "kind": sp.kind, "physical_mass_kg": round(m_p, 4),
                        "built_mass_kg": round(built_mass(p), 4),
                        "virtual_mass_kg": round(partition.m_v, 4),
                        "top_model": top.kind, "top_missing_mass_kg": round(top.missing_mass, 4)}}
    if ideal:
        loading = ideal_loading(p, n_steps)
        return partition, loading, info
    if p["loading.model"] == "pure-delay":
        tau_t = p["loading.delay_ms"] + p["loading.table_extra_delay_ms"]
        tau_a = p["loading.delay_ms"] + p["loading.actuator_extra_delay_ms"]
        loading = pure_delay_loading(p, partition, n_steps, 1e-3 * tau_t, 1e-3 * tau_a)
        info["loading"] = {"model": "pure-delay", "delay_ms": p["loading.delay_ms"],
                           "table_delay_ms": tau_t, "actuator_delay_ms": tau_a}
        return partition, loading, info
    tvc, table_entry = table_control(p)
    tau_t, tau_a = channel_delays(p)
    model_t, model_a = model_delays(p)
    plant = actuator_plant(p)
    if isinstance(compensator, CrossCompensation):
        compensator.mode = p["cross.mode"]
        compensator.table_delay_s = tau_t
    compensator.reset(plant)
    loading = table_actuator_loading(p, partition, u_g, compensator, n_steps, rng, tvc)
    info["loading"] = {"control": p["actuator.control"],
                       "table_delay_ms": round(tau_t * 1e3, 3),
                       "actuator_delay_ms": round(tau_a * 1e3, 3),
                       "table_model_delay_ms": None if model_t is None else round(model_t * 1e3, 3),
                       "actuator_model_delay_ms": round(model_a * 1e3, 3)}
    info["table_control"] = table_entry
    if not loading.series:
        info["loading"]["natural_velocity_damping_ns_m"] = round(
            loading.inner.natural_velocity_damping, 2)
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid floors and the whole structure's reference.

    Hybrid: floor 1 computed (base), floor 2 from the computed floor 1 and the
    measured drift and relative acceleration, the top floors computed on top
    of them. Displacements relative to the ground, absolute accelerations.
    ``reference``: the whole structure under the test's motion
    (:func:`test_motion`; the table is a loading device here, not the
    ground); ``reference_target``: under the raw record.
    """
    d1 = record["base.floor1.disp"]
    d2 = d1 + record["interface.drift"]
    a2 = record["interface.floor_acc"]
    record.add("hybrid.floor1.disp", d1)
    record.add("hybrid.floor1.abs_acc", record["base.floor1.abs_acc"])
    record.add("hybrid.floor2.disp", d2)
    record.add("hybrid.floor2.abs_acc", a2)
    for f in range(3, n_floors(p) + 1):
        record.add(f"hybrid.floor{f}.disp", d2 + record[f"top.floor{f}.rel_disp"])
        record.add(f"hybrid.floor{f}.abs_acc", a2 + record[f"top.floor{f}.rel_acc"])
    dt, _ = loop_steps(p)
    whole = whole_structure(p)
    _, _, a_g = test_motion(p, ground_acc)
    for prefix, acc in (("reference", a_g), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(n_floors(p)):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])
