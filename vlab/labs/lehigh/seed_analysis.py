"""Seed 002's own analysis on the displacement kind: :class:`LehighAnalysis` (issue 26).

The lab file of ``kind = "displacement"`` with ``[lab] analysis =
"vlab.labs.lehigh.seed_analysis:LehighAnalysis"`` (vlab/labs/lehigh_3story/
lab.toml, the shipped preset) runs lehigh-3story on the kind: the DBF's three
floors as joint channels, the bracing DOF ``brace1`` undriven, the MR damper a
kind device on it, the ideal actuators by the kind's path rule
(``loading.ideal = "path"``). What seed 002 defines beyond the kind comes from
here, built from the seed's parameters by the Lehigh lab's own code
(:class:`~vlab.labs.lehigh.lab.LehighLab`):

* its parameters (``motion.intensity``, ``motion.time_scale``, ``structure.*``,
  ``damper.*``, ``dbf.*``, ``identification.*`` …; the kind's own keys keep the
  kind's names: ``partition.integrator`` for ``substructure.integrator``,
  ``actuator.kp`` for ``servo.kp``, ``hydraulics.valve_time_constant`` for
  ``actuator.valve_time_constant``);
* the applied ground motion (intensity and time scale on the loop grid);
* the partition: the analytical floors plus, ideal, the DBF floors' mass; the
  ground-inertia vector with the bracing mass lumped on its floor;
* the damper law: the (overdriven) clipped-optimal regulator designed on the
  identified DBF (the seed's commissioning), fed with the computed absolute
  floor accelerations;
* the report: the identification summary, the law's name, J1–J8 of the run and
  of its reference, the drift and damper peaks; the outputs ``floorI.*`` and
  ``damper1.force`` against the whole structure with the damper and the same
  law (:func:`vlab.labs.lehigh.structure.simulate_reference`).
"""

from __future__ import annotations

import numpy as np

from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.multi_actuator_partition import MultiActuatorPartition
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.labs.displacement.seed import SeedAnalysis
from vlab.params import ParamSet

from .parameters import ACTUATORS, N_DBF_FLOORS

__all__ = ["LehighAnalysis", "Lehigh9Analysis", "RENAMED"]

#: Lehigh key → the displacement kind's key holding the same value
RENAMED = {"substructure.integrator": "partition.integrator", "servo.kp": "actuator.kp",
           "actuator.valve_time_constant": "hydraulics.valve_time_constant"}


class LehighAnalysis(SeedAnalysis):
    """lehigh-3story's analysis on a displacement lab (see the module)."""

    #: the seed's plan: its reference with the dampers and their law (not the kind's linear one)
    plan_assumptions = ("reference simulation with an ideal loading system (the specimen follows "
                        "the computed response exactly); nominal parameters")
    _control = None

    @property
    def seed_lab(self):
        """The Lehigh lab whose code this analysis runs (:data:`~vlab.labs.lehigh.lab.LEHIGH_3STORY`)."""
        from .lab import LEHIGH_3STORY
        return LEHIGH_3STORY

    def params(self) -> tuple:
        """Lehigh's parameters the kind does not declare (the kind's keep its names)."""
        from vlab.labs.displacement.schema import base_params
        kind = {q.key for q in base_params()}
        return tuple(q for q in self.seed_lab.PARAMS if q.key not in kind and q.key not in RENAMED)

    def lehigh_params(self, p) -> ParamSet:
        """The run's values as the Lehigh lab's :class:`~vlab.params.ParamSet`."""
        lab = self.seed_lab
        values = {}
        for q in lab.PARAMS:
            key = RENAMED.get(q.key, q.key)
            if key in p.declared:
                values[q.key] = p[key]
        return ParamSet(lab.PARAMS, values)

    def outputs(self, lab):
        """``floorI.disp``, ``floorI.abs_acc`` and ``damper1.force`` (the seed's)."""
        return self.seed_lab.OUTPUTS

    def applied_ground(self, lab, p, ground_acc):
        """The seed's intensity and time scale on the loop grid."""
        lp = self.lehigh_params(p)
        return self.seed_lab.applied_ground(lp, ground_acc, self.seed_lab.loop_steps(lp)[0])

    def partition(self, lab, p, ground_acc, ideal):
        """The analytical floors (ideal: plus the DBF floors' mass) on three actuators."""
        L, lp = self.seed_lab, self.lehigh_params(p)
        dt, _ = L.loop_steps(lp)
        nf = L.case.n_floors
        ma, ca, ka = L.analytical(lp)
        mp = lp["dbf.floor_mass"]
        gm = np.diag(ma).copy()
        gm[:N_DBF_FLOORS] += mp
        for fl in L.case.damper_floors:
            gm[fl - 1] += lp["dbf.brace_mass"]       # the bracing mass's ground inertia, lumped
        m_comp = ma.copy()
        if ideal:
            m_comp[:N_DBF_FLOORS, :N_DBF_FLOORS] += np.eye(N_DBF_FLOORS) * mp
        comp = LinearStructure(m_comp, ca, ka, np.ones(nf),
                               tuple(f"floor{i + 1}" for i in range(nf)),
                               supported=not (nf == 9 and lp["structure.model"] == "seed-matrices"))
        name = lp["substructure.integrator"]
        opts = {"hold": "linear"} if name == "exact-linear" else {}
        integ = make_integrator("exact" if name == "exact-linear" else name, comp.M, comp.C,
                                comp.K, dt, **opts)
        return MultiActuatorPartition(comp, integ, [0, 1, 2], ACTUATORS, gm, ground_acc)

    def pure_delay_loading(self, lab, p, partition, ground_acc, n_steps):
        """``actuator.model = pure-delay``: the seed's ideal actuators ``actuator.delay_ms`` late."""
        from .pure_delay import PureDelayDBFLoading
        L, lp = self.seed_lab, self.lehigh_params(p)
        return PureDelayDBFLoading(L, lp, ground_acc, partition, L.damper_law(lp), n_steps,
                                   1e-3 * lp["actuator.delay_ms"])

    def device_law(self, lab, p):
        """The seed's damper law (``damper.control``), designed on its identified DBF."""
        return self.seed_lab.damper_law(self.lehigh_params(p))

    def run_report(self, lab, p, run, ideal):
        """The seed's identification summary and the damper law's name (realistic: the control's)."""
        L, lp = self.seed_lab, self.lehigh_params(p)
        out = {"applied_motion": {"intensity": lp["motion.intensity"],   # as applied: rehearsal
                                  "time_scale": lp["motion.time_scale"]},
               "damper_control": lp["damper.control"],
               "identification": L.identification(lp)["summary"]}
        if not ideal and self._control is not None:
            out["actuator_control"] = self._control.describe()
        if not ideal and lp["actuator.model"] == "pure-delay":
            out["actuator_model"] = {"kind": "pure-delay", "delay_ms": lp["actuator.delay_ms"]}
        self._control = None
        return out

    def add_outputs(self, lab, p, record, ground_acc):
        """Hybrid, reference (whole structure + damper + the same law) and uncontrolled outputs."""
        from .structure import simulate_reference
        L, lp = self.seed_lab, self.lehigh_params(p)
        dt, _ = L.loop_steps(lp)
        ug = L.applied_ground(lp, ground_acc, dt)
        n, nf, nd = record.n, L.case.n_floors, L.n_dampers
        for i in range(1, nf + 1):
            record.add(f"hybrid.floor{i}.disp", record[f"comp.floor{i}.disp"])
            record.add(f"hybrid.floor{i}.abs_acc", record[f"comp.floor{i}.rel_acc"] + ug[1:n + 1])
        for j in range(1, nd + 1):
            measured = f"damper{j}.force_measured"          # the kind's device (else pure delay's)
            record.add(f"hybrid.damper{j}.force",
                       record[measured if measured in record else f"damper{j}.force"])
        ref = simulate_reference(L, lp, ug[: n + 1], dt, L.damper_law(lp), lp["reference.substeps"])
        unc = simulate_linear(L.whole(lp).linear(), ug[: n + 1], dt)
        for prefix in ("reference", "reference_target"):
            for i in range(nf):
                record.add(f"{prefix}.floor{i + 1}.disp", ref["x"][1:, i])
                record.add(f"{prefix}.floor{i + 1}.abs_acc", ref["abs_acc"][1:, i])
            for j in range(nd):
                record.add(f"{prefix}.damper{j + 1}.force", ref["damper_force"][1:, j])
        for j in range(nd):
            record.add(f"reference.damper{j + 1}.current", ref["current"][1:, j])
            record.add(f"reference.damper{j + 1}.command_v", ref["command"][1:, j])
        for i in range(nf):
            record.add(f"uncontrolled.floor{i + 1}.disp", unc[0][1:, i])
            record.add(f"uncontrolled.floor{i + 1}.abs_acc", unc[2][1:, i])

    def compensators(self, lab):
        """The seed's MIMO model-based controllers (``mimo-model-based``, ``diagonal-model-based``)."""
        from vlab.controllers.mimo import BoundController
        from vlab.controllers.mimo_model_based import DiagonalModelBased, MimoModelBased
        return (BoundController(MimoModelBased, ACTUATORS),
                BoundController(DiagonalModelBased, ACTUATORS))

    def sensors(self, lab, p, ideal):
        """The seed's DAQ: three LVDTs, three load cells, the dampers' LVDTs (in that order)."""
        return self.seed_lab.sensors(self.lehigh_params(p), ideal)

    def device_noise(self, lab, p, rng, n_steps):
        """The dampers' load-cell noise for every step, then their current monitors' (the seed's order)."""
        L, lp = self.seed_lab, self.lehigh_params(p)
        nd = L.n_dampers
        f = rng.standard_normal((n_steps + 2, nd)) * lp["sensors.damper_force_noise"]
        i = rng.standard_normal((n_steps + 2, nd)) * 0.01
        return np.ascontiguousarray(np.stack([f, i], axis=2))

    def controllers(self, lab, p, compensator, run):
        """The actuators' control reset with the MIMO servo model identified on the set-up."""
        from .compensation import _configure_compensators
        L, lp = self.seed_lab, self.lehigh_params(p)
        f, h, coh = L.servo_identification(lp)
        #: the run's control, described by :meth:`run_report` (called next by the kind's assemble)
        self._control = _configure_compensators(L, lp, compensator, f, h, coh, L.loop_steps(lp)[0])
        return self._control

    def interlock(self, lab, p, specimen):
        """The DBF's storey-drift interlock (``limits.drift``)."""
        from vlab.loading.interlocks import StoreyDriftInterlock
        return StoreyDriftInterlock(specimen, [f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)],
                                    self.lehigh_params(p)["limits.drift"])

    def identify(self, lab, p, seed=None) -> dict:
        """``vlab identify``: the seed's 3 × 3 servo transfer matrix with the specimen on."""
        return self.seed_lab.identify(self.lehigh_params(p), seed)

    def stability(self, lab, p, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """``vlab stability``: the seed's critical delay of the three-actuator partition."""
        return self.seed_lab.stability(self.lehigh_params(p), compensator, seed, n_samples,
                                       scheduler)

    def plan_demands(self, lab, p, ground, dt):
        """``vlab plan``: the seed's actuator and storey-drift demands."""
        return self.seed_lab.plan_demands(self.lehigh_params(p), ground, dt)

    def site_interface(self, lab, p):
        """``vlab serve``: the three DBF floors as the seed's lab exposes them."""
        return self.seed_lab.site_interface(self.lehigh_params(p))

    def extra_report(self, lab, p, record, ideal):
        """J1–J8 of the run and of its reference, the drift and the damper's peaks."""
        return self.seed_lab.extra_report(self.lehigh_params(p), record, ideal)


class Lehigh9Analysis(LehighAnalysis):
    """lehigh-9story's analysis on a displacement lab (two dampers; the 9-storey benchmark's floors)."""

    @property
    def seed_lab(self):
        """:data:`~vlab.labs.lehigh.lab.LEHIGH_9STORY`."""
        from .lab import LEHIGH_9STORY
        return LEHIGH_9STORY
