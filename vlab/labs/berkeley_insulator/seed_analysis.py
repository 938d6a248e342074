"""berkeley-insulator as a lab file of the shake-table kind: the seed's own analysis.

``[lab] kind = "shake-table"``, ``analysis =
"vlab.labs.berkeley_insulator:BerkeleyAnalysis"``: the kind runs the table,
its controller, the partition (the SDOF support computed under the
insulator, ``partition.type = "table"``), the DAQ and the compiled loop; the
seed's analysis (:class:`BerkeleyAnalysis`, hooks of
:class:`vlab.labs.shake_table.seed.SeedAnalysis`) supplies what seed 003
defines beyond a lab file:

* the insulator post and the support by their figures (``insulator.*``,
  ``support.*``): the physical model is the specimen file regenerated from
  them (:func:`.specimen.build_physical`), the support is
  ``m, c = 2ζ√(km), k = m(2πf)²`` (:func:`.specimen.support_structure`);
* the DAQ in the seed's order (its noise is drawn in it): the table's LVDT,
  accelerometer and ΔP, the base load cell (``specimen.load_cell``, the
  kind's name of the force fed back), the top accelerometer and the two
  base strain gauges (from the torque at the flange hinge);
* the outputs ``support.*`` and ``insulator.*``, against the virtual
  conventional shake-table test (``reference.*``, :func:`.reference.conventional_test`)
  and the linearised whole model (``reference_target.*``);
* its report sections (insulator and support design figures, the whole
  structure's modes; after the run: identified insulator frequency, peak base
  strain against the failure strain, :func:`.analysis.extra_report`).
"""

from __future__ import annotations

import numpy as np

from vlab.labs.shake_table.seed import SeedAnalysis
from vlab.params import ParamSet

from .parameters import OUTPUT_MEANINGS, OUTPUTS, PARAMS

__all__ = ["BerkeleyAnalysis", "seed_params"]

#: the seed's own parameters (the kind has the table, loop, hydraulics and sensors)
_OWN = ("support.", "insulator.", "sensors.strain_noise", "specimen.rig_file",
        "table.platform_mass")
#: the kind's names of what berkeley's parameters call otherwise
_RENAMED = {"substructure.integrator": "partition.integrator"}


def seed_params(p: ParamSet) -> ParamSet:
    """berkeley's parameter set with the values of the lab's ``p`` (its own design functions take it).

    Parameters
    ----------
    p : ParamSet
        The shake-table lab's parameters.
    """
    bp = ParamSet(PARAMS)
    for key in bp.values:
        src = _RENAMED.get(key, key)
        if src in p.values:
            bp.values[key] = p.values[src]
    # the table actuator: the kind's piston area and rated flow (berkeley's design writes
    # force capacity / supply pressure and velocity capacity × area); written only where they
    # differ from what berkeley's figures give, so that the shipped file is regenerated bit for bit
    if "table.piston_area" in p.values:
        from .parameters import actuator_specs
        spec = actuator_specs(bp)[0]
        area, flow = p["table.piston_area"], p["table.rated_flow"]
        if not _close(area, spec.piston_area_m2):
            bp.values["table.force_capacity"] = area * bp["hydraulics.supply_pressure"]
        if not _close(flow, spec.rated_flow_m3_s) or not _close(area, spec.piston_area_m2):
            bp.values["table.velocity_capacity"] = flow / area
    return bp


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b))


class BerkeleyAnalysis(SeedAnalysis):
    """Seed 003's own parts on the shake-table kind (module docstring)."""

    from vlab.labs.kind import LabKind as _LabKind
    plan_assumptions = _LabKind.plan_assumptions
    del _LabKind
    sweep_summary = ("f_ss_over_f_ins", "peak_base_strain", "peak_base_strain_ratio",
                     "cst_peak_base_strain", "stroke_demand_m")     # analysis.SWEEP_SUMMARY

    def params(self) -> tuple:
        """``support.*``, ``insulator.*``, ``sensors.strain_noise``, ``specimen.rig_file``."""
        return tuple(q for q in PARAMS if q.key.startswith(_OWN))

    # ------------------------------------------------------------------ the physical half
    def check_specimen(self, lab, p) -> None:
        """The insulator chain against the physics step (:func:`.specimen._check_physics_step`)."""
        from .insulator import insulator_design
        from .specimen import _check_physics_step
        bp = seed_params(p)
        _check_physics_step(bp, insulator_design(bp))

    def specimen_files(self, lab) -> dict:
        """The conventional-test rig (``specimen.rig_file``)."""
        from .parameters import RIG_FILE
        return {"specimen.rig_file": RIG_FILE}

    def physical_model(self, lab, p, ideal: bool = False):
        """The specimen file regenerated from ``insulator.*`` (ideal: the post alone, fixed base)."""
        from .specimen import build_physical
        return build_physical(seed_params(p), ideal=ideal)

    def sensors(self, lab, p, ideal: bool) -> list:
        """The seed's DAQ (:func:`.specimen.sensors`), the base load cell as ``specimen.load_cell``."""
        from dataclasses import replace
        from .specimen import sensors
        return [replace(s, name="specimen.load_cell") if s.name == "insulator.load_cell" else s
                for s in sensors(seed_params(p), ideal)]

    def recorded_sensors(self, lab) -> tuple:
        """The insulator's channels: load cell, top accelerometer, both strain gauges."""
        return ("specimen.load_cell", "insulator.top_acc", "insulator.strain_a",
                "insulator.strain_b")

    def recorded_mujoco(self, lab) -> tuple:
        """The hold-down's overturning moment (torque sensor at the platform, about y), N·m."""
        return (("table.holddown_moment", "holddown", 1),)

    # ------------------------------------------------------------------ the table channel
    def compensators(self) -> tuple:
        """Seed 003's feed-forward error compensator (:class:`.commissioning.TableFeedforwardError`)."""
        from .commissioning import TableFeedforwardError
        return (TableFeedforwardError,)

    def table_plant(self, lab, p, compensator):
        """The bare table, identified (:func:`.commissioning.table_plant_model`).

        ``simulate`` runs the bare table; the two-pole-plus-delay model is
        identified only for a compensator that uses it (not the feed-forward
        error compensator, not none).
        """
        from vlab.controllers.base import Compensator
        from vlab.controllers.feedforward_error import FeedforwardError
        from .commissioning import table_plant_model
        needs_model = not isinstance(compensator, FeedforwardError) and \
            type(compensator) is not Compensator
        return table_plant_model(seed_params(p), with_model=needs_model)

    def realistic_report(self, lab, p, info: dict, compensator) -> dict:
        """berkeley's ``table`` section (controller, oil column, valve gain) and ``feedforward_error``."""
        import math
        from vlab.controllers.feedforward_error import FeedforwardError
        from .insulator import insulator_design
        from .parameters import actuator_specs
        bp = seed_params(p)
        (act,) = actuator_specs(bp)
        m_move = bp["table.platform_mass"] + insulator_design(bp).total_mass
        info["table"] = {"control": p["table.control"],
                         "oil_column_hz": round(math.sqrt(act.oil_stiffness_n_m / m_move)
                                                / (2 * math.pi), 2),
                         "valve_velocity_gain_m_s_per_v": round(act.velocity_capacity_m_s /
                                                                act.voltage_limit_v, 5)}
        if isinstance(compensator, FeedforwardError) and compensator.poly is None:
            tv, te = compensator.table_v, compensator.table_e
            slope = float(te[-1] / tv[-1]) if tv[-1] > 0 else 0.0
            info["feedforward_error"] = {"v_max_m_s": round(float(tv[-1]), 4),
                                         "error_at_v_max_mm": round(1e3 * float(te[-1]), 3),
                                         "equivalent_delay_ms": round(1e3 * slope, 3)}
        return info

    def table_acceleration(self, lab, p, record, ground_acc, dt: float):
        """The table accelerometer against the computed support top's motion (its displacement target)."""
        from vlab.table_fidelity import following_support
        return following_support(record["table.measured"], record["table.disp_target"], dt,
                                 target_is_displacement=True)

    def substructure(self, lab, p):
        """The SDOF support of ``support.*`` (:func:`.specimen.support_structure`)."""
        from .specimen import support_structure
        return support_structure(seed_params(p))

    def whole_structure(self, lab, p):
        """The linearised conventional test: support + insulator chain (:func:`.reference.linearised_conventional`)."""
        from .reference import linearised_conventional
        return linearised_conventional(seed_params(p)).structure

    def specimen_mass(self, lab, p) -> float:
        """The insulator's mass (post, fitting and flange), kg."""
        from .insulator import insulator_design
        return insulator_design(seed_params(p)).total_mass

    def moving_mass(self, lab, p) -> float:
        """The platform and the insulator, kg."""
        from .insulator import insulator_design
        bp = seed_params(p)
        return bp["table.platform_mass"] + insulator_design(bp).total_mass

    def table_inertia(self, lab, p) -> tuple:
        """The pure-delay table's force: the platform's inertia plus the load cell."""
        return seed_params(p)["table.platform_mass"], (("specimen.load_cell", 1.0),)

    # ------------------------------------------------------------------ outputs and reports
    def outputs(self, lab):
        """``support.disp``, ``support.abs_acc``, ``insulator.top_abs_acc``, ``.base_strain``, ``.base_force``."""
        return OUTPUTS, OUTPUT_MEANINGS

    def add_outputs(self, lab, p, record, ground_acc: np.ndarray) -> None:
        """Hybrid, the virtual conventional test (``reference``) and the linear model (``reference_target``)."""
        from .reference import conventional_test, linear_reference
        bp = seed_params(p)
        n = record.n
        record.add("hybrid.support.disp", record["comp.support.rel_disp"])
        record.add("hybrid.support.abs_acc", record["comp.support.abs_acc"])
        record.add("hybrid.insulator.top_abs_acc", record["daq.insulator.top_acc"])
        record.add("hybrid.insulator.base_strain", record["daq.insulator.strain_a"])
        record.add("hybrid.insulator.base_force", record["interface.force"])
        cst = conventional_test(bp, ground_acc)
        lin = linear_reference(bp, ground_acc)
        for name in OUTPUTS:
            record.add(f"reference.{name}", cst[name][1:n + 1])
            record.add(f"reference_target.{name}", lin[name][1:n + 1])

    def run_report(self, lab, p, ideal: bool) -> dict:
        """The insulator's and the support's design figures, the whole structure's modes."""
        from .reference import coupled_frequencies
        from .insulator import insulator_design
        from .specimen import support_structure
        bp = seed_params(p)
        d, s = insulator_design(bp), support_structure(bp)
        f_c, z_c = coupled_frequencies(bp)
        return {"insulator": {"height_m": d.height, "mass_kg": round(d.total_mass, 2),
                              "frequency_hz": round(d.frequency_hz, 4),
                              "damping_pct": round(100 * d.damping_ratio, 3),
                              "porcelain_alone_hz": round(d.rod_frequency_hz, 3),
                              "flange_stiffness_Nm_rad": round(d.flange_stiffness, 1),
                              "failure_strain": bp["insulator.failure_strain"]},
                "support": {"mass_kg": float(s.M[0, 0]), "stiffness_N_m": round(float(s.K[0, 0]), 1),
                            "damping_N_s_m": round(float(s.C[0, 0]), 2),
                            "frequency_hz": bp["support.frequency_hz"],
                            "f_ss_over_f_ins": round(bp["support.frequency_hz"] / d.frequency_hz, 4)},
                "whole_structure_modes": {"frequency_hz": [round(float(x), 4) for x in f_c[:2]],
                                          "damping_pct": [round(100 * float(x), 3) for x in z_c[:2]]}}

    # ------------------------------------------------------------------ capabilities
    def identify(self, lab, p, seed=None) -> dict:
        """The table with the insulator on, identified (:func:`.planning.identify`)."""
        from .planning import identify
        return identify(seed_params(p), seed)

    def stability(self, lab, p, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """The partition's delay stability (:func:`.planning.stability`)."""
        from .planning import stability
        return stability(seed_params(p), compensator, seed, n_samples, scheduler)

    def plan_demands(self, lab, p, ground, dt: float):
        """Table and base-strain demands from the linear reference (:func:`.planning.plan_demands`)."""
        from .planning import plan_demands
        return plan_demands(seed_params(p), ground, dt)

    def sweep_defaults(self, lab, p) -> dict:
        """:func:`.analysis.sweep_defaults`."""
        from .analysis import sweep_defaults
        return sweep_defaults(seed_params(p))

    def sweep_metrics(self, lab, p, result) -> dict:
        """:func:`.analysis.sweep_metrics` (the strain gauges' ``daq.*`` columns)."""
        from .analysis import sweep_metrics
        return sweep_metrics(seed_params(p), result,
                             strains=("daq.insulator.strain_a", "daq.insulator.strain_b"))

    def sweep_plot(self, lab, rows: list, path) -> None:
        """Peak base strain against f_ss/f_ins (:func:`.analysis.sweep_plot`)."""
        from .analysis import sweep_plot
        sweep_plot(rows, path)

    def extra_report(self, lab, p, record, ideal: bool) -> dict:
        """Identified insulator frequency (RTHS, CST), peak base strain (:func:`.analysis.extra_report`)."""
        from .analysis import extra_report
        return extra_report(seed_params(p), record, ideal, table_acc="table.measured",
                            table_target="table.disp_target")
