"""The generic ``shake-table`` lab kind: a lab file and an MJCF, no Python.

A table carries the physical specimen — storeys on chained slide joints in
the MJCF — and reproduces a ground motion; the lab file chooses the
partition (:mod:`.partitions`):

* ``partition.type = "table"`` (berkeley-insulator's family): the table
  reproduces the ground motion, plus the response of a computed support under
  the specimen when there is a ``[substructure]`` (displacement partition on
  the table motion, the measured base force fed back); without one, a
  conventional shake-table test;
* ``partition.type = "force"`` (jhu-4story's family): computed storeys above
  the specimen, driven by the top physical floor's measured acceleration; a
  force-controlled actuator at that floor applies the first computed storey's
  force;
* ``partition.type = "unified"`` (ub-3story's family): one storey built, the
  storeys below and above it computed; the table and an actuator at the
  storey's floor share the loads (mass splitting ``partition.alpha_m``, load
  splitting ``partition.alpha_l``, ``partition.alpha_p``; :mod:`.unified`).

Modules: :mod:`.schema` (the lab file), :mod:`.specimen` (the MJCF: checks,
linearisation, hardware, sensors), :mod:`.loading` (realistic and ideal
loading systems), :mod:`.partitions` (partitions, whole structure, outputs),
:mod:`.planning` (demands for ``vlab plan``), :mod:`.rig` (the rollers' friction
and damping, the physics-step rule, manual TVC's ΔP feedback). The schema and two worked
examples: ``docs/LAB_GUIDE.md`` (Route 3), ``examples/frame_on_table*/``.

A seed's own analysis (``[lab] analysis = "MODULE:NAME"``, :mod:`.seed`)
adds parameters, report sections, its reference structure and its own
``identify``, ``stability`` and ``plan``; every hook defaults to the kind's.

``identify`` and ``stability``: :mod:`.identify`, :mod:`.stability`; the
pure-delay loading system their checks use: :mod:`.pure_delay`
(``table.model = pure-delay``, ``CH.model = pure-delay``).

``vlab iterate`` (:mod:`vlab.iterate`) plays the hybrid test, or with a
computed support the table with the specimen alone. Not offered (yet):
``serve`` (a table moves the specimen's base: the genericClient protocol
carries displacements relative to the ground); ``identify`` and ``stability``
with the unified partition, unless a seed analysis offers its own (ub-3story's
``UbAnalysis``; the unified partition asks the analysis for the physical model,
the DAQ, the report's sections and the actuator compensator's plant,
:meth:`.seed.SeedAnalysis.force_plant`).

The table's controller is three-variable control tuned at commissioning
(``table.control = tvc``, ``table.tvc_tuning = auto``: :mod:`.commissioning`),
or the PID servo (``table.control = pid``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import linalg

from vlab import mjcf
from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.partition import ForceBasedPartition
from vlab.hybrid.structure import LinearStructure
from vlab.labs.kind import LabKind
from vlab.params import Param, ParamSet
from vlab.table_fidelity import following_motion, following_support

from .loading import IdealLoading, TableLoading, force_loop
from .loop_shaping import controller_params, is_loop_shaping
from .partitions import ConventionalTablePartition, SupportTablePartition, whole_structure
from .pure_delay import PureDelayLoading, delay_params, pure_delay
from . import unified
from .rig import physics_step, rig_params
from .schema import ShakeTableConfig, params, read_config
from .seed import SeedAnalysis, load_analysis
from .specimen import actuator_specs, linear_specimen, rigid_masses

__all__ = ["ShakeTableLab", "preset_from_lab_file"]


class ShakeTableLab(LabKind):
    """A shake-table lab described by a lab file (the preset's ``kind``).

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.

    Attributes
    ----------
    cfg : ShakeTableConfig
        What the file says.
    analysis : SeedAnalysis
        The seed's own analysis (``[lab] analysis``; :mod:`.seed`), or the kind alone.
    force_channel : str or None
        The force actuator's name.
    PARAMS, ACTUATORS, SENSORS, OUTPUTS : tuple
        The preset's parameters, channels, DAQ channels and outputs.
    """

    not_servable_because = ("its shake table moves the specimen's base, and the genericClient "
                            "protocol carries displacements relative to the ground only")
    plan_assumptions = ("the exact whole-structure response on the motion (the specimen "
                        "linearised from its MJCF, the computed part as the lab file gives it), "
                        "an ideal table and force actuator along it; the table's force: rigid "
                        "mass, rollers and the specimen's base shear; nominal parameters")

    def __init__(self, path: Path, doc: dict):
        self.path = Path(path)
        #: the Preset this lab is the kind of (set by :func:`preset_from_lab_file`)
        self.preset = None
        self.cfg: ShakeTableConfig = read_config(self.path, doc)
        cfg = self.cfg
        self.unified = cfg.partition == "unified"
        if cfg.specimen_path.parent == mjcf.asset_path(cfg.specimen_path.name).parent:
            self.specimen_files = {"specimen.file": cfg.specimen_path.name}  # a shipped asset
        from vlab.labfile import _fail
        head = doc.get("lab", {})
        self.analysis: SeedAnalysis = (load_analysis(lambda what: _fail(self.path, what),
                                                     head["analysis"])
                                       if "analysis" in head else SeedAnalysis())
        for what in ("plan_assumptions", "identify_assumptions", "stability_assumptions",
                     "sweep_summary"):
            if getattr(self.analysis, what):
                setattr(self, what, getattr(self.analysis, what))
        self.force_channel = cfg.channel["actuator"] if cfg.channel else None
        if cfg.specimen_path.parent == mjcf.asset_path(cfg.specimen_path.name).parent:
            self.specimen_files = {"specimen.file": cfg.specimen_path.name,  # a shipped asset
                                   **self.analysis.specimen_files(self)}
        self.PARAMS = self._declare()
        p = ParamSet(self.PARAMS)
        self.analysis.check_specimen(self, p)
        self.ACTUATORS = ("table",) + ((self.force_channel,) if self.force_channel else ())
        self.feedback_sensors = {"table": "table.lvdt"}
        if self.force_channel:
            self.feedback_sensors[self.force_channel] = f"{self.force_channel}.load_cell"
        n_floors = len(cfg.joints) + (cfg.substructure.n_dof if cfg.substructure else 0)
        self.OUTPUTS = tuple(f"floor{i + 1}.{q}" for i in range(n_floors) for q in ("disp", "abs_acc"))
        where = "the table" if cfg.substructure is None or cfg.partition == "force" else "the ground"
        self.output_meanings = {}
        for i in range(n_floors):
            self.output_meanings[f"floor{i + 1}.disp"] = f"floor {i + 1} displacement relative to {where}, m"
            self.output_meanings[f"floor{i + 1}.abs_acc"] = f"floor {i + 1} absolute acceleration, m/s²"
        own = self.analysis.outputs(self)
        if own is not None:
            self.OUTPUTS, self.output_meanings = tuple(own[0]), dict(own[1])
        elif not cfg.joints:
            raise _fail(self.path, "[specimen] joints = []: only with a seed analysis that names "
                                   "the outputs ([lab] analysis); list the storeys' slide joints")
        self.SENSORS = tuple(f"floor{j + 1}.acc" for j in range(len(cfg.joints))) + tuple(
            f"floor{j + 1}.lvdt" for j in range(len(cfg.lvdts))) + (
            "table.lvdt", "table.acc", "table.dp_force") + (
            ("specimen.load_cell",) if cfg.partition == "table" and cfg.substructure else ()) + (
            (f"{self.force_channel}.load_cell",) if self.force_channel else ()) + (
            (f"{self.force_channel}.velocity",) if self.force_channel and cfg.channel["velocity"]
            else ())
        if cfg.daq:
            self.SENSORS = cfg.daq
        if own is not None or self.unified:
            self.SENSORS = tuple(s.name for s in self.analysis.sensors(self, p, False))

    def _declare(self) -> tuple[Param, ...]:
        from vlab.labfile import _fail
        base = (list(params(self.force_channel)) + list(delay_params(self.force_channel))
                + (list(unified.params(self.force_channel)) if self.cfg.partition == "unified" else [])
                + (list(controller_params(self.force_channel)) if self.force_channel else [])
                + list(rig_params(self.cfg)) + list(self.analysis.params()))
        by_key = {q.key: q for q in base}
        values = dict(self.cfg.values)
        values["specimen.file"] = ("specimen", "file", str(self.cfg.specimen_path))
        out = []
        for q in base:
            if q.key in values:
                table, key, raw = values.pop(q.key)
                if q.key == "specimen.file":
                    pass
                elif q.key.startswith("specimen.") and isinstance(raw, str) and raw:
                    from vlab.labfile import specimen_path
                    raw = str(specimen_path(self.path, key, raw))   # a file beside the lab file
                else:
                    raw = _parse(self.path, table, key, q, raw)
                q = Param(q.key, raw,
                          q.unit, q.meaning, q.choices, q.minimum, q.maximum)
            out.append(q)
        if values:
            table, key, _ = values[sorted(values)[0]]
            allowed = sorted(k.rpartition(".")[2] for k in by_key
                             if table.startswith("parameters") and k.startswith(table[11:] + "."))
            raise _fail(self.path, f"[{table}] {key}: not a parameter of a shake-table lab; "
                                   f"allowed: {', '.join(allowed) or 'loop, hydraulics, sensors tables'}")
        return tuple(out)

    # ------------------------------------------------------------------ the physical half
    def loop_steps(self, p: ParamSet) -> tuple[float, float]:
        """Control step and physics step (:func:`.rig.physics_step`; by default the file's timestep), s.

        Parameters
        ----------
        p : ParamSet
        """
        dt = 1.0 / p["loop.rate_hz"]
        return dt, physics_step(p, mjcf.load_spec(mjcf.specimen_file(p, "")).option.timestep)

    def build_physical(self, p: ParamSet, ideal: bool = False):
        """The specimen file (ideal: with the table welded, :func:`.specimen.build_physical`).

        Parameters
        ----------
        p : ParamSet
        ideal : bool
        """
        return self.analysis.physical_model(self, p, ideal)

    def actuator_specs(self, p: ParamSet) -> tuple:
        """The table's (and force actuator's) :class:`~vlab.loading.hydraulics.HydraulicActuatorSpec`.

        Parameters
        ----------
        p : ParamSet
        """
        return actuator_specs(self.cfg, p)

    def whole_structure(self, p: ParamSet) -> LinearStructure:
        """The whole structure (the seed analysis's, :meth:`.seed.SeedAnalysis.whole_structure`).

        Parameters
        ----------
        p : ParamSet
        """
        return self.analysis.whole_structure(self, p)

    def kind_whole_structure(self, p: ParamSet) -> LinearStructure:
        """The kind's whole structure, floors numbered as the outputs (:func:`.partitions.whole_structure`).

        Parameters
        ----------
        p : ParamSet
        """
        if self.unified:
            return unified.whole_structure(self, p)
        return whole_structure(self.cfg, linear_specimen(self.cfg, p), rigid_masses(self.cfg, p)[1])

    def modes_hz(self, p: ParamSet) -> np.ndarray:
        """Undamped natural frequencies of the whole structure, Hz, ascending.

        Parameters
        ----------
        p : ParamSet
        """
        w = self.whole_structure(p)
        return np.sqrt(np.maximum(linalg.eigvalsh(w.K, w.M), 0.0)) / (2 * np.pi)

    # ------------------------------------------------------------------ channels
    def table_plant(self, p: ParamSet) -> PlantModel:
        """The table's displacement loop as its compensator sees it.

        Under PID: first order, ``ω = k_p·K_v`` (delay ``1/ω``). Under TVC: the
        tuned loop predicted on the table FRF identified at commissioning
        (:func:`vlab.loading.tvc_tuning.displacement_loop`), its delay the
        phase slope over 0.5–10 Hz.

        Parameters
        ----------
        p : ParamSet
        """
        import control as ct
        if p["table.control"] == "tvc":
            from vlab.loading.table_commissioning import tvc_plant_model
            from .commissioning import identify_table, table_control
            return tvc_plant_model(identify_table(self, p), table_control(self, p)[0],
                                   self.loop_steps(p)[0])
        spec = actuator_specs(self.cfg, p)[0]
        w = max(p["table.kp"] * spec.velocity_capacity_m_s / spec.voltage_limit_v, 1e-6)
        return PlantModel(dt=self.loop_steps(p)[0], tf=ct.tf([w], [1.0, w]), delay_s=1.0 / w)

    def force_plant(self, p: ParamSet) -> PlantModel:
        """The force loop with a still reaction, ``ω_f/(τ_v s² + s + ω_f)`` (its delay ≈ 1/ω_f).

        ``unified``: the actuator's inner loop (:func:`.unified.actuator_plant`).
        With ``CH.controller = loop-shaping``: the closed loop of the design
        (:func:`.loop_shaping.force_plant_model`, ``CH.compensator_model``).

        Parameters
        ----------
        p : ParamSet
        """
        if self.unified:
            return unified.actuator_plant(self, p)
        if is_loop_shaping(self, p):
            from .loop_shaping import design, force_plant_model
            return force_plant_model(self, p, design(self, p)[0])
        loop = force_loop(self, p)
        return PlantModel(dt=self.loop_steps(p)[0], tf=loop.closed_loop_tf(),
                          delay_s=1.0 / loop.omega)

    def plant_model(self, p: ParamSet) -> PlantModel:
        """The primary channel's model (the force loop's, else the table's).

        Parameters
        ----------
        p : ParamSet
        """
        return self.force_plant(p) if self.force_channel else self.table_plant(p)

    # ------------------------------------------------------------------ a run
    def assemble(self, p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
                 rng: np.random.Generator):
        """Partition, loading system and report entries of one run (see :class:`LabKind`).

        Parameters
        ----------
        p : ParamSet
        ground_acc : ndarray
            Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
        compensator : Compensator or dict
            The primary channel's, or ``{channel: compensator}`` (ignored with ``ideal``).
        ideal : bool
        rng : numpy.random.Generator
        """
        if self.unified:
            return unified.assemble(self, p, ground_acc, compensator, ideal, rng)
        cfg = self.cfg
        dt, _ = self.loop_steps(p)
        n_steps = len(ground_acc) - 1
        sub = self.analysis.substructure(self, p)
        integ = make_integrator(p["partition.integrator"], sub.M, sub.C, sub.K, dt) if sub else None
        if cfg.partition == "force":
            partition = ForceBasedPartition(sub, integ, float(cfg.storey_k[0]), float(cfg.storey_c[0]),
                                            ground_acc, n_physical_floors=len(cfg.joints))
            partition.channels = self.ACTUATORS
        elif sub is None:
            partition = ConventionalTablePartition(ground_acc, dt, p["table.highpass_hz"])
        else:
            partition = SupportTablePartition(sub, integ, ground_acc, dt, cfg.dof,
                                              highpass_hz=p["table.highpass_hz"], channel="table")
        specs = actuator_specs(cfg, p)
        info = dict(self.analysis.run_report(self, p, ideal))
        delayed = not ideal and pure_delay(self, p)
        if ideal or delayed:
            if cfg.partition == "table" and sub is not None:
                ratio = self.analysis.specimen_mass(self, p) / float(sub.M[cfg.dof, cfg.dof])
                if ratio >= 1.0 / 3.0:
                    what = "--ideal" if ideal else "table.model=pure-delay"
                    raise InputError(f"{what}: the specimen is {ratio:.2f} of the mass of the "
                                     f"substructure DOF under it; the ideal table's explicit "
                                     f"coupling needs < 1/3 (raise that mass)")
            if ideal:
                return (partition, IdealLoading(self, p, partition, ground_acc, n_steps),
                        self.analysis.loading_report(self, p, ideal, info))
            info["loading_model"] = {"kind": "pure-delay", "table_delay_ms": p["table.delay_ms"]}
            if self.force_channel:
                c = self.force_channel
                info["loading_model"][f"{c}_delay_ms"] = (p[f"{c}.delay_ms"] if p[f"{c}.model"]
                                                          == "pure-delay" else 0.0)
            return (partition, PureDelayLoading(self, p, partition, ground_acc, n_steps),
                    self.analysis.loading_report(self, p, ideal, info))
        comps = compensator if isinstance(compensator, dict) else {self.ACTUATORS[-1]: compensator}
        table_comp = comps.get("table") or (Compensator() if not self.force_channel else None)
        if table_comp is not None:
            table_comp.reset(self.analysis.table_plant(self, p, table_comp))
        force_comp = None
        if self.force_channel:
            force_comp = comps.get(self.force_channel) or Compensator()
            force_plant = self.force_plant(p)
            force_comp.reset(force_plant)
        loading = TableLoading(self, p, partition, ground_acc, table_comp, force_comp, n_steps, rng)
        m_move = self.analysis.moving_mass(self, p)
        info["table"] = {"oil_column_hz": round(float(np.sqrt(specs[0].oil_stiffness_n_m / m_move)
                                                      / (2 * np.pi)), 2),
                         "servo_crossover_hz": round(1.0 / (2 * np.pi * self.table_plant(p).delay_s), 2),
                         "chamber_volume_l": round(1e3 * specs[0].oil_volume_m3, 4)}
        info["table_control"] = loading.table_control
        if self.force_channel and is_loop_shaping(self, p):
            from .loop_shaping import design, force_loop_entry
            info["force_loop"] = force_loop_entry(design(self, p)[0], force_plant)
        elif self.force_channel:
            loop = force_loop(self, p)
            info["force_loop"] = {"bandwidth_hz": p[f"{self.force_channel}.bandwidth_hz"],
                                  "velocity_compensation": loop.kappa,
                                  "predicted_delay_ms": round(1e3 / loop.omega, 3),
                                  "chamber_volume_l": round(1e3 * specs[1].oil_volume_m3, 4)}
        info = self.analysis.realistic_report(self, p, info, table_comp)
        return partition, loading, self.analysis.loading_report(self, p, ideal, info)

    def structure_info(self, p: ParamSet) -> dict:
        """The report's ``structure`` section: modes, partition, the specimen as linearised.

        Parameters
        ----------
        p : ParamSet
        """
        if self.unified:
            return unified.structure_info(self, p)
        mck = linear_specimen(self.cfg, p)
        on_table, base = rigid_masses(self.cfg, p)
        return {"modes_hz": [round(float(f), 6) for f in self.modes_hz(p)],
                "partition": self.cfg.partition,
                "specimen": {"floor_masses_kg": [round(float(m), 6) for m in np.diag(mck[0])],
                             "stiffness_n_m": np.round(mck[2], 6).tolist(),
                             "damping_n_s_m": np.round(mck[1], 6).tolist(),
                             "rigid_mass_on_table_kg": on_table,
                             "base_plate_kg": base}}

    def add_outputs(self, p: ParamSet, record, ground_acc: np.ndarray) -> None:
        """Hybrid floors and the exact whole-structure references (:func:`.partitions.add_outputs`).

        Parameters
        ----------
        p : ParamSet
        record : Record
        ground_acc : ndarray
            Target ground acceleration, samples at t = 0 … the last step.
        """
        self.analysis.add_outputs(self, p, record, ground_acc)

    def extra_report(self, p: ParamSet, record, ideal: bool) -> dict:
        """The seed analysis's report sections (:meth:`.seed.SeedAnalysis.extra_report`; default none).

        Parameters
        ----------
        p : ParamSet
        record : Record
        ideal : bool
        """
        return self.analysis.extra_report(self, p, record, ideal)

    def table_acceleration(self, p: ParamSet, record, ground_acc: np.ndarray, dt: float):
        """The table's acceleration tracking (the seed analysis's; by default :meth:`kind_table_acceleration`)."""
        return self.analysis.table_acceleration(self, p, record, ground_acc, dt)

    def kind_table_acceleration(self, p: ParamSet, record, ground_acc: np.ndarray, dt: float):
        """The table accelerometer against the motion's reference, or the computed support's.

        The table follows a computed support with a ``[substructure]`` under a
        table partition; otherwise it reproduces the motion.
        """
        if self.cfg.substructure is not None and self.cfg.partition in ("table", "unified"):
            return following_support(record["table.measured"], record["table.target"], dt)
        return following_motion(record["table.measured"], ground_acc, dt, float(p["table.highpass_hz"]))

    # ------------------------------------------------------------------ sweeps (the seed analysis's)
    def sweep_defaults(self, p) -> dict:
        """:meth:`.seed.SeedAnalysis.sweep_defaults`."""
        return self.analysis.sweep_defaults(self, p)

    def sweep_metrics(self, p, result) -> dict:
        """:meth:`.seed.SeedAnalysis.sweep_metrics`."""
        return self.analysis.sweep_metrics(self, p, result)

    def sweep_plot(self, rows: list, path) -> None:
        """:meth:`.seed.SeedAnalysis.sweep_plot`."""
        return self.analysis.sweep_plot(self, rows, path)

    # ------------------------------------------------------------------ capabilities
    def plan_demands(self, p: ParamSet, ground: np.ndarray, dt: float):
        """Table (and force actuator) demands for ``vlab plan`` (:mod:`.planning`).

        Parameters
        ----------
        p : ParamSet
        ground : ndarray
            Applied ground acceleration at the loop rate, m/s².
        dt : float
            Control step, s.
        """
        return self.analysis.plan_demands(self, p, ground, dt)

    def identify(self, p: ParamSet, seed=None) -> dict:
        """The table (and force actuator) with the specimen on (:func:`.identify.identify`).

        Parameters
        ----------
        p : ParamSet
        seed : int, optional
            Seed of the excitation.
        """
        return self.analysis.identify(self, p, seed)

    def stability(self, p: ParamSet, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """Critical and expected delay of the partition (:func:`.stability.stability`).

        Parameters
        ----------
        p : ParamSet
        compensator : str, object or None
        seed : int, optional
        n_samples, scheduler
            Unused (no parameter uncertainty).
        """
        return self.analysis.stability(self, p, compensator, seed, n_samples, scheduler)

    def offers(self, capability) -> bool:
        """As :meth:`LabKind.offers`; the unified partition has no identify or stability of the
        kind's, only a seed analysis's own, and a sweep plot is only ever the analysis's."""
        name = capability.__name__
        if name == "sweep_plot" or (self.unified and name in ("identify", "stability")):
            return getattr(type(self.analysis), name) is not getattr(SeedAnalysis, name)
        return super().offers(capability)

    def _not_unified(self, command: str) -> None:
        if self.unified:
            raise InputError(f"vlab {command}: not offered (yet) for a shake-table lab of "
                             f"partition type 'unified' ({self.path}); allowed: table, force")


def _parse(path: Path, table: str, key: str, q: Param, raw):
    from vlab.labfile import _fail
    what = "true or false" if q.kind is bool else f"{q.kind.__name__} ({q.unit})"
    if isinstance(raw, (list, dict)) or (q.kind is not bool and isinstance(raw, bool)):
        raise _fail(path, f"[{table}] {key} = {raw!r}: expected {what}")
    if q.choices and raw not in q.choices:
        raise _fail(path, f"[{table}] {key} = {raw!r}: unknown; allowed: {', '.join(q.choices)}")
    try:
        return q.parse(raw)
    except InputError as exc:
        raise _fail(path, f"[{table}] {key}: {exc}") from None


def preset_from_lab_file(path: Path, doc: dict):
    """The :class:`~vlab.labs.Preset` of a ``kind = "shake-table"`` lab file.

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    """
    from vlab.controllers.force_control import PseudoInverseFeedforward
    from vlab.labfile import _string, preset_defaults
    from vlab.labs import Preset, compensators_with
    lab = ShakeTableLab(path, doc)
    own = tuple(lab.analysis.compensators())
    comps = (compensators_with(PseudoInverseFeedforward, *own) if lab.force_channel
             else compensators_with(*own))
    defaults = preset_defaults(path, doc, comps, "a shake-table lab")
    force = lab.force_channel
    lab.preset = Preset(
        partition="unified" if lab.unified else "force" if force else "displacement",
        source=_string(path, "lab", "source",
                       doc.get("lab", {}).get("source", f"lab file {path}")),
        params=lab.PARAMS, actuators=lab.ACTUATORS, sensors=lab.SENSORS, outputs=lab.OUTPUTS,
        compensators=comps, kind=lab,
        compensated_channels=((force,) if lab.unified else (force, "table") if force
                              else ("table",)), **defaults)
    return lab.preset
