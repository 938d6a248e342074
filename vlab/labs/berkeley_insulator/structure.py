"""The hybrid test of berkeley-insulator.

The partition with its computed support, the loading system and the outputs.
"""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.feedforward_error import FeedforwardError
from vlab.errors import InputError
from vlab.hybrid.displacement_partition import DisplacementPartition
from vlab.hybrid.integrators import make_integrator
from vlab.params import ParamSet

from .loading import IdealTableLoading, PureDelayTableLoading, TableLoading
from .parameters import OUTPUTS, actuator_specs, loop_steps
from .reference import conventional_test, coupled_frequencies, linear_reference
from .insulator import insulator_design
from .specimen import support_structure
from .table_control import table_control
from .commissioning import table_plant_model


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator: Compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and design figures of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator
        Table-channel compensator (ignored with ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    s = support_structure(p)
    integ = make_integrator(p["substructure.integrator"], s.M, s.C, s.K, dt)
    partition = DisplacementPartition(s, integ, ground_acc, dt, "support",
                                      highpass_hz=p["table.highpass_hz"])
    d = insulator_design(p)
    (act,) = actuator_specs(p)
    f_c, z_c = coupled_frequencies(p)
    info = {"insulator": {"height_m": d.height, "mass_kg": round(d.total_mass, 2),
                          "frequency_hz": round(d.frequency_hz, 4),
                          "damping_pct": round(100 * d.damping_ratio, 3),
                          "porcelain_alone_hz": round(d.rod_frequency_hz, 3),
                          "flange_stiffness_Nm_rad": round(d.flange_stiffness, 1),
                          "failure_strain": p["insulator.failure_strain"]},
            "support": {"mass_kg": float(s.M[0, 0]), "stiffness_N_m": round(float(s.K[0, 0]), 1),
                        "damping_N_s_m": round(float(s.C[0, 0]), 2),
                        "frequency_hz": p["support.frequency_hz"],
                        "f_ss_over_f_ins": round(p["support.frequency_hz"] / d.frequency_hz, 4)},
            "whole_structure_modes": {"frequency_hz": [round(float(x), 4) for x in f_c[:2]],
                                      "damping_pct": [round(100 * float(x), 3) for x in z_c[:2]]}}
    if ideal or p["table.model"] == "pure-delay":
        ratio = d.total_mass / float(s.M[0, 0])
        if ratio >= partition.explicit_mass_ratio_limit():
            raise InputError(f"--ideal: the insulator ({d.total_mass:.4g} kg) is {ratio:.2f} of "
                             f"the support mass; the ideal table's explicit coupling needs < 1/3 "
                             "(raise support.mass)")
        if ideal:
            loading = IdealTableLoading(p, partition, n_steps)
        else:
            loading = PureDelayTableLoading(p, partition, n_steps, 1e-3 * p["table.delay_ms"])
            info["table"] = {"model": "pure-delay", "delay_ms": p["table.delay_ms"]}
    else:
        if isinstance(compensator, dict):
            compensator = compensator["table"]
        needs_model = not isinstance(compensator, FeedforwardError) and \
            type(compensator) is not Compensator
        compensator.reset(table_plant_model(p, with_model=needs_model))
        loading = TableLoading(p, compensator, n_steps, rng)
        m_move = p["table.platform_mass"] + d.total_mass
        info["table"] = {"control": p["table.control"],
                         "oil_column_hz": round(math.sqrt(act.oil_stiffness_n_m / m_move) / (2 * math.pi), 2),
                         "valve_velocity_gain_m_s_per_v": round(act.velocity_capacity_m_s / act.voltage_limit_v, 5)}
        info["table_control"] = table_control(p)[1]
        if isinstance(compensator, FeedforwardError) and compensator.poly is None:
            tv, te = compensator.table_v, compensator.table_e
            slope = float(te[-1] / tv[-1]) if tv[-1] > 0 else 0.0
            info["feedforward_error"] = {"v_max_m_s": round(float(tv[-1]), 4),
                                         "error_at_v_max_mm": round(1e3 * float(te[-1]), 3),
                                         "equivalent_delay_ms": round(1e3 * slope, 3)}
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid, virtual conventional test, exact linear model.

    ``hybrid``: support displacement and absolute acceleration computed,
    insulator top acceleration, base strain (−x gauge) and base force measured.
    ``reference``: the virtual conventional shake-table test
    (:func:`conventional_test`) on the same ground motion.
    ``reference_target``: the exact response of the linearised whole model
    (:func:`linear_reference`).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    record : Record
        The run's histories.
    ground_acc : ndarray
        Ground acceleration at the loop step from t = 0, m/s².
    """
    n = record.n
    record.add("hybrid.support.disp", record["comp.support.rel_disp"])
    record.add("hybrid.support.abs_acc", record["comp.support.abs_acc"])
    record.add("hybrid.insulator.top_abs_acc", record["insulator.top_acc_measured"])
    record.add("hybrid.insulator.base_strain", record["insulator.strain_a"])
    record.add("hybrid.insulator.base_force", record["interface.force"])
    cst = conventional_test(p, ground_acc)
    lin = linear_reference(p, ground_acc)
    for name in OUTPUTS:
        record.add(f"reference.{name}", cst[name][1:n + 1])
        record.add(f"reference_target.{name}", lin[name][1:n + 1])
