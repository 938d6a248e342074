"""The computational half of vrths-benchmark.

The reference and numerical structures, the partition and the outputs.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.hybrid.benchmark_partition import DisplacementInterfacePartition, split_at_dof
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.params import ParamSet

from .parameters import ACTUATORS, CASES, DOF, K_REFERENCE, N_DOF, loop_steps
from vlab.labs.displacement.interlock import instability_monitor
from vlab.labs.displacement.loading import ControllerSet, PrescribedLoading, ServoLoading

from .specimen import build_physical, built_specimen, servo_rig
from .plant import _plant_for_run, nominal_plant
from .commissioning import identified_plant, plant_model


def _case(p: ParamSet) -> tuple[float, float]:
    return CASES[int(p["case"])]


def whole_structure(p: ParamSet) -> LinearStructure:
    """The reference 3-DOF structure of the case (classical modal damping).

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    """
    from vlab.stability import modal_damping_matrix
    m, zeta = _case(p)
    M = m * np.eye(N_DOF)
    C = modal_damping_matrix(M, K_REFERENCE, zeta)
    C = 0.5 * (C + C.T)
    return LinearStructure(M, C, K_REFERENCE, dof_names=("floor1", "floor2", "floor3"))


def numerical_structure(p: ParamSet) -> LinearStructure:
    """``M_N, C_N, K_N``: the reference structure less the nominal specimen at DOF 1.

    The partition is planned with the nominal specimen (a lab subtracts what it
    believes the specimen to be); a drawn ``k_e`` changes the physical half only.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    """
    nom = nominal_plant(p)
    return split_at_dof(whole_structure(p), DOF, nom.m_e, nom.c_e, nom.k_e)


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator: Compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and report entries of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator
        Actuator compensator (ignored with ``ideal``); reset here on the plant
        identified on the virtual set-up (or on the pure delay).
    ideal : bool
    rng : numpy.random.Generator
        Plant uncertainty (when sampled) then sensor noise.

    Returns
    -------
    (partition, loading, info) : tuple
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    whole = whole_structure(p)
    num = numerical_structure(p)
    integ = make_integrator(p["substructure.integrator"], num.M, num.C, num.K, dt)
    partition = DisplacementInterfacePartition(num, whole.M @ whole.iota, integ, ground_acc,
                                               DOF, ACTUATORS[0], dissipation=whole.C)
    info: dict = {"case": int(p["case"])}
    if ideal:
        loading = _prescribed(p, nominal_plant(p), n_steps, strokes=True)
        return partition, loading, info
    pp, sampled = _plant_for_run(p, rng)
    info["plant"] = {"sampled": sampled, **{k: round(v, 6) for k, v in pp.as_dict().items()}}
    monitor = instability_monitor(p, partition)
    if p["actuator.model"] == "pure-delay":
        tau = p["actuator.delay_ms"] * 1e-3
        compensator.reset(PlantModel(dt=dt, tf=None, delay_s=tau))
        loading = _prescribed(p, pp, n_steps, True, ControllerSet(ACTUATORS, siso=[compensator]),
                              tau, rng, monitor)
        info["actuator_model"] = {"kind": "pure-delay", "delay_ms": p["actuator.delay_ms"]}
        return partition, loading, info
    model = plant_model(p, pp)
    compensator.reset(model)
    loading = ServoLoading(servo_rig(p, pp), n_steps, ControllerSet(ACTUATORS, siso=[compensator]),
                           rng, monitor)
    ident = identified_plant(p, pp)
    info["identified_plant"] = {"delay_ms": round(ident.delay_s * 1e3, 3),
                                "equivalent_delay_ms": round(ident.equivalent_delay_s * 1e3, 3),
                                "fit_error_pct": round(ident.fit_error_pct, 3)}
    return partition, loading, info


def _prescribed(p: ParamSet, pp, n_steps: int, strokes: bool, controllers=None,
                delay_s: float = 0.0, rng=None, monitor=None) -> PrescribedLoading:
    """The kind's prescribed-motion loading on the specimen alone: ideal, or a pure delay."""
    spec = build_physical(p, True, pp)
    m_e, c_e, k_e = built_specimen(spec.compile())
    noise = None if rng is None else [[p["sensors.lvdt_noise"], p["sensors.force_noise"]]]
    return PrescribedLoading(spec, loop_steps(p)[0], ("specimen",), np.eye(1), ACTUATORS,
                             n_steps, controllers, delay_s, rng, noise,
                             [p["actuator.stroke"]] if strokes else None, monitor,
                             {"specimen.stiffness": k_e, "specimen.damping": c_e,
                              "specimen.mass": m_e})


def tested_structure(p: ParamSet, k_e: float | None = None, c_e: float | None = None,
                     m_e: float | None = None) -> LinearStructure:
    """The structure a run actually tests: the numerical part plus the specimen built.

    ``M_N, C_N, K_N`` (planned with the nominal specimen) with the physical
    specimen's ``m_e, c_e, k_e`` added back at DOF 1 — the reference structure
    itself when the specimen is nominal.

    Parameters
    ----------
    p : ParamSet
    k_e, c_e, m_e : float, optional
        The specimen's stiffness (N/m), damping (N·s/m) and mass (kg); nominal when omitted.
    """
    nom = nominal_plant(p)
    num = numerical_structure(p)
    k_e = nom.k_e if k_e is None else float(k_e)
    c_e = nom.c_e if c_e is None else float(c_e)
    m_e = nom.m_e if m_e is None else float(m_e)
    M, C, K = (np.array(a, dtype=float) for a in (num.M, num.C, num.K))
    M[DOF, DOF] += m_e
    C[DOF, DOF] += c_e
    K[DOF, DOF] += k_e
    return LinearStructure(M, C, K, num.iota, num.dof_names)


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid (numerical DOFs) and reference floors.

    Hybrid displacements and accelerations are those of the numerical
    substructure (DOF 1 is the displacement commanded to the specimen);
    absolute acceleration = relative + ground. ``reference``: the exact
    response of the structure the run tests, :func:`tested_structure` with
    the specimen actually built (a drawn ``k_e`` under uncertainty; the
    benchmark's reference structure for the nominal one); the ground motion
    is imposed exactly (no shake table), so ``reference_target`` is the same.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    record : vlab.record.Record
        The finished run (columns are added to it).
    ground_acc : ndarray
        Ground acceleration of the run, m/s² (samples at t = 0 … the last step).
    """
    ag = record["ground_acc"]
    for i in range(1, N_DOF + 1):
        record.add(f"hybrid.floor{i}.disp", record[f"comp.floor{i}.rel_disp"])
        record.add(f"hybrid.floor{i}.abs_acc", record[f"comp.floor{i}.rel_acc"] + ag)
    dt, _ = loop_steps(p)
    ke, ce, me = record["specimen.stiffness"], record["specimen.damping"], record["specimen.mass"]
    structure = (tested_structure(p, ke[0], ce[0], me[0]) if len(ke) else whole_structure(p))
    x, _v, a_abs = simulate_linear(structure, ground_acc, dt)
    for prefix in ("reference", "reference_target"):
        for i in range(N_DOF):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])
