"""The generic ``displacement`` kind: N ≥ 1 displacement actuators, a lab file and an MJCF, no Python.

The numerical substructure (matrices, or a shear building) is given in the lab
file; the physical specimen is an MJCF file on a fixed reaction. Each
``[[channel]]`` (:mod:`.schema`) is one servo-hydraulic actuator — the MJCF
actuator it names, an oil column (``dyntype="integrator"``, ``gainprm = k_h``,
``biasprm = 0 -k_h``) — imposing the displacement of one DOF of the numerical
substructure on one interface coordinate of the specimen: a slide or hinge
joint, or a fixed tendon (e.g. ``q₁ + q₂`` of two nested storey joints: the
absolute displacement of floor 2). The measured forces go back into the
numerical equation (:class:`~vlab.hybrid.benchmark_partition.
DisplacementInterfacePartition` with one channel,
:class:`~vlab.hybrid.multi_actuator_partition.MultiActuatorPartition` with
several); the ground motion acts on the whole structure's mass (the specimen
does not feel it).

The reference simulation is the whole structure: the numerical part plus the
specimen linearised *from its MJCF* at the interface coordinates
(:mod:`.specimen`: full coupled mass, damping and stiffness matrices), so an
edit of the specimen file changes both halves alike.

Loading systems (:mod:`.loading`): realistic, a P servo-controller per
channel on a servo-valve driving the file's oil column, LVDTs and load cells
in one :class:`~vlab.loading.sensors.SensorArray`, interlocks over all
channels; ideal (``--ideal``), the coordinates follow their targets exactly
and the forces are MuJoCo's inverse dynamics (``mj_inverse``). Compensation:
one library compensator per channel (``--compensator NAME`` sets every
channel's; ``{channel: compensator}`` through the API) or one MIMO
controller over all channels (``channels``, :mod:`vlab.controllers.mimo`).

Before lab time (:mod:`.planning`): ``plan`` (demands per channel from the
reference), ``serve`` (the channels' DOFs as the interface), ``identify``
(the closed servo loops with the specimen on) and ``stability`` (critical
delay of the partition against the loop's measured delay).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from scipy import linalg

from vlab import mjcf
from vlab.controllers.base import PlantModel
from vlab.errors import InputError
from vlab.hybrid.benchmark_partition import DisplacementInterfacePartition
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.multi_actuator_partition import MultiActuatorPartition
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.labs.kind import LabKind
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.sensors import Sensor
from vlab.params import ParamSet, loop_steps

from vlab.loading.hydraulics import ServoValve

from .devices import LawDesign, check_devices, devices_note, read_device_law, run_devices
from .interlock import instability_monitor
from .loading import PrescribedLoading, ServoLoading, ServoRig, controller_set
from .planning import PLAN_ASSUMPTIONS
from .schema import Channel, channel_value, numerical_substructure, read_lab_file
from .seed import NOMINAL, RunPlant, SeedAnalysis, load_analysis
from .servo import BenchmarkServoValve, benchmark_gain, benchmark_plant_tf, servo_row
from .specimen import (SpecimenAtInterface, check_specimen, integrator_name, interface_model,
                       load_cell_sensor, load_physical, lvdt_sensor)

__all__ = ["DisplacementLab", "GenericDisplacementLab", "preset_from_lab_file",
           "numerical_substructure"]


class DisplacementLab(LabKind):
    """A displacement-partition lab described by a lab file (the preset's ``kind``).

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.

    Attributes
    ----------
    channels : tuple of Channel
        The loading channels, in the order of the report and of the interface.
    numerical : LinearStructure
        The numerical substructure.
    """

    plan_assumptions = PLAN_ASSUMPTIONS

    def __init__(self, path: Path, doc: dict):
        from vlab.labfile import _fail
        head = doc.get("lab", {}) if isinstance(doc.get("lab", {}), dict) else {}
        #: the seed's own analysis (``[lab] analysis``; :mod:`.seed`), or the kind alone
        self.analysis: SeedAnalysis = (load_analysis(lambda what: _fail(path, what),
                                                     head["analysis"])
                                       if "analysis" in head else SeedAnalysis())
        lf = read_lab_file(path, doc, self.analysis.params())
        for_analysis = self.analysis
        if for_analysis.plan_assumptions:
            self.plan_assumptions = for_analysis.plan_assumptions
        if for_analysis.identify_assumptions:
            self.identify_assumptions = for_analysis.identify_assumptions
        if for_analysis.stability_assumptions:
            self.stability_assumptions = for_analysis.stability_assumptions
        self.path = path
        self.specimen_path = lf.specimen_path
        self.channels: tuple[Channel, ...] = lf.channels
        #: the specimen's control devices (``[[device]]``, :mod:`.devices`)
        self.devices = lf.devices
        #: joints of the specimen no channel drives (``[specimen] undriven``; :mod:`.path`)
        self.undriven = lf.undriven
        #: the regulated device laws' settings (``[device_law]``)
        self.device_law = read_device_law(lambda what: _fail(path, what), doc)
        self.numerical = lf.numerical
        self.shorthand = lf.shorthand
        self.PARAMS = lf.params
        if self.specimen_path.parent == mjcf.asset_path(self.specimen_path.name).parent:
            self.specimen_files = {"specimen.file": self.specimen_path.name}  # a shipped asset
        self.ACTUATORS = tuple(ch.name for ch in self.channels)
        n = self.numerical.n_dof
        self.OUTPUTS = (self.analysis.outputs(self) or
                        tuple(f"floor{i + 1}.{q}" for i in range(n) for q in ("disp", "abs_acc")))
        self.feedback_sensors = {ch.name: f"{ch.name}.lvdt" for ch in self.channels}
        self.default_compensator = "none"
        #: the Preset this lab is the kind of (set by :func:`preset_from_lab_file`)
        self.preset = None
        # the specimen must be usable: its coordinates and oil columns exist
        check_specimen(self.specimen_path, self.channels, self.undriven)
        if self.devices and not for_analysis.plan_assumptions:
            self.plan_assumptions = self.plan_assumptions + devices_note(self.devices, on=False)
            check_devices(mjcf.load_spec(self.specimen_path).compile(), self.devices,
                          f"specimen file {str(self.specimen_path)!r}")

    @property
    def n_channels(self) -> int:
        """Number of loading channels."""
        return len(self.channels)

    # ------------------------------------------------------------------ the specimen
    def build_physical(self, p: ParamSet, ideal: bool = False, run: RunPlant = NOMINAL
                       ) -> mujoco.MjSpec:
        """The specimen file with each channel's LVDT and load cell (and the loop's physics step).

        Parameters
        ----------
        p : ParamSet
        ideal : bool
            Unused: the ideal loading system prescribes the motion on the same model.
        run : RunPlant
            The run's edits of the file's joints (:meth:`SeedAnalysis.run_plant`).
        """
        spec = load_physical(mjcf.specimen_file(p, ""), self.channels, p["loop.dt_physics_s"])
        for name, edits in run.specimen.items():
            joint = spec.joint(name)
            if "stiffness" in edits:
                joint.stiffness[0] = edits["stiffness"]
            if "damping" in edits:
                joint.damping[0] = edits["damping"]
        return spec

    def interface_model(self, p: ParamSet, run: RunPlant = NOMINAL) -> SpecimenAtInterface:
        """The specimen linearised from its MJCF at the channels' coordinates (:mod:`.specimen`).

        Parameters
        ----------
        p : ParamSet
        run : RunPlant
            The run's edits of the file.
        """
        return interface_model(self.build_physical(p, run=run), self.channels, self.undriven)

    def specimen_linear(self, p: ParamSet, run: RunPlant = NOMINAL) -> tuple[float, float, float]:
        """One channel: the specimen's mass (kg), damping (N·s/m), stiffness (N/m) at its DOF.

        Parameters
        ----------
        p : ParamSet
        run : RunPlant
            The run's edits of the file.
        """
        s = self.interface_model(p, run)
        return float(s.M[0, 0]), float(s.C[0, 0]), float(s.K[0, 0])

    def numerical_structure(self, p: ParamSet) -> LinearStructure:
        """The numerical substructure of these parameters (the file's, or its seed analysis's).

        Parameters
        ----------
        p : ParamSet
        """
        return self.analysis.numerical(self, p)

    @property
    def dofs(self) -> list[int]:
        """The 0-based numerical DOFs the channels impose, in channel order."""
        return [ch.dof for ch in self.channels]

    def whole_structure(self, p: ParamSet) -> LinearStructure:
        """Numerical substructure plus the specimen at the interface DOFs (the reference structure).

        Parameters
        ----------
        p : ParamSet
        """
        sm = self.interface_model(p)
        s = self.numerical_structure(p)
        M, C, K = (np.array(a, dtype=float) for a in (s.M, s.C, s.K))
        ix = np.ix_(self.dofs, self.dofs)
        M[ix] += sm.M
        C[ix] += sm.C
        K[ix] += sm.K
        return LinearStructure(M, C, K, s.iota, s.dof_names)

    def modes_hz(self, p: ParamSet) -> np.ndarray:
        """Undamped natural frequencies of the whole structure, Hz, ascending.

        Parameters
        ----------
        p : ParamSet
        """
        w = self.whole_structure(p)
        return np.sqrt(np.maximum(linalg.eigvalsh(w.K, w.M), 0.0)) / (2 * np.pi)

    # ------------------------------------------------------------------ the loading system
    def loop_steps(self, p: ParamSet) -> tuple[float, float]:
        """Control step and physics step (by default the file's own timestep), s.

        Parameters
        ----------
        p : ParamSet
        """
        return loop_steps(p, automatic_s=float(mjcf.load_spec(mjcf.specimen_file(p, "")).option.timestep))

    def oil_column_stiffness(self, p: ParamSet) -> list[float]:
        """Each channel's oil-column stiffness ``k_h`` from the specimen file, N/m.

        Parameters
        ----------
        p : ParamSet
        """
        model = self.build_physical(p).compile()
        return [float(model.actuator_gainprm[mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_ACTUATOR, ch.actuator), 0]) for ch in self.channels]

    def actuator_specs(self, p: ParamSet) -> tuple[HydraulicActuatorSpec, ...]:
        """Each channel's actuator; its chamber volume from the file's oil-column stiffness.

        Parameters
        ----------
        p : ParamSet
        """
        out = []
        for ch, k_h in zip(self.channels, self.oil_column_stiffness(p)):
            area, beta = channel_value(p, ch, "piston_area"), channel_value(p, ch, "bulk_modulus")
            out.append(HydraulicActuatorSpec(
                piston_area_m2=area, oil_volume_m3=4 * beta * area ** 2 / k_h, bulk_modulus_pa=beta,
                supply_pressure_pa=p["hydraulics.supply_pressure"],
                rated_flow_m3_s=channel_value(p, ch, "rated_flow"),
                valve_time_constant_s=channel_value(p, ch, "valve_time_constant"),
                leakage_m3_s_pa=channel_value(p, ch, "leakage"),
                stroke_m=channel_value(p, ch, "stroke"), voltage_limit_v=p["daq.dac_limit_v"]))
        return tuple(out)

    def sensors(self, p: ParamSet, ideal: bool = False) -> list[Sensor]:
        """Each channel's LVDT (m) and load cell (N): noise and A/D quantisation over their ranges.

        Parameters
        ----------
        p : ParamSet
        ideal : bool
            Exact sensors.
        """
        q = 0.0 if ideal else 2.0 ** -(p["sensors.adc_bits"] - 1)
        out = []
        for ch in self.channels:
            out += [Sensor(f"{ch.name}.lvdt", lvdt_sensor(ch), unit="m",
                           noise_rms=0.0 if ideal else channel_value(p, ch, "lvdt_noise"),
                           resolution=channel_value(p, ch, "lvdt_range") * q),
                    Sensor(f"{ch.name}.load_cell", load_cell_sensor(ch), unit="N",
                           noise_rms=0.0 if ideal else channel_value(p, ch, "force_noise"),
                           resolution=channel_value(p, ch, "force_range") * q)]
        return out

    def channel_bandwidth(self, p: ParamSet, ch: Channel) -> float:
        """A channel's servo-loop crossover ``ω = k_p·Q_max/(A·u_max)``, rad/s.

        Parameters
        ----------
        p : ParamSet
        ch : Channel
        """
        spec = self.actuator_specs(p)[self.channels.index(ch)]
        return max(channel_value(p, ch, "kp") * spec.velocity_capacity_m_s / spec.voltage_limit_v,
                   1e-6)

    def channel_plant(self, p: ParamSet, ch: Channel, run: RunPlant = NOMINAL) -> PlantModel:
        """The model a channel's compensator is reset with (:meth:`SeedAnalysis.channel_plant`).

        Parameters
        ----------
        p : ParamSet
            The run's values.
        ch : Channel
        run : RunPlant
        """
        return self.analysis.channel_plant(self, p, ch, run)

    def closed_form_plant(self, p: ParamSet, ch: Channel, run: RunPlant = NOMINAL) -> PlantModel:
        """One channel's loop from its parameters: the pure delay, the benchmark servo's
        closed form ``G(s)``, or first order ``ω/(s + ω)`` (proportional servo).

        Parameters
        ----------
        p : ParamSet
        ch : Channel
        run : RunPlant
            The run's edits of the specimen file.
        """
        import control as ct
        dt = self.loop_steps(p)[0]
        if channel_value(p, ch, "model") == "pure-delay":
            return PlantModel(dt=dt, tf=None, delay_s=channel_value(p, ch, "delay_ms") * 1e-3)
        if channel_value(p, ch, "servo") == "benchmark":
            i = self.channels.index(ch)
            sm = self.interface_model(p, run)
            b = self.benchmark_servo(p, ch, self.oil_column_stiffness(p)[i])
            tf = benchmark_plant_tf(b, float(sm.M[i, i]), float(sm.C[i, i]), float(sm.K[i, i]))
            den = np.asarray(tf.den[0][0], float)
            return PlantModel(dt=dt, tf=tf, delay_s=float(den[-2] / den[-1]))
        w = self.channel_bandwidth(p, ch)
        return PlantModel(dt=dt, tf=ct.tf([w], [1.0, w]), delay_s=1.0 / w)

    def plant_model(self, p: ParamSet):
        """The channels' model: a PlantModel (one channel) or a MimoPlantModel (several).

        Several channels: the diagonal of first-order loops ``ω_i/(s + ω_i)``
        (inputs ``CH_command``, outputs ``CH_measured``); the coupling through
        the specimen is left out (stiff oil columns under position control
        keep it small: ``vlab identify`` measures it).

        Parameters
        ----------
        p : ParamSet
        """
        if self.n_channels == 1:
            return self.channel_plant(p, self.channels[0])
        from vlab.controllers.mimo import MimoPlantModel, named_state_space
        w = np.array([self.channel_bandwidth(p, ch) for ch in self.channels])
        ss = named_state_space(-np.diag(w), np.diag(w), np.eye(len(w)), np.zeros((len(w),) * 2),
                               self.ACTUATORS)
        return MimoPlantModel(dt=self.loop_steps(p)[0], channels=self.ACTUATORS, ss=ss,
                              delay_s=1.0 / w)

    def default_compensator_factory(self):
        """A new instance of the lab's default compensator (``[compensation] default``)."""
        from vlab.controllers.library import COMPENSATORS
        return COMPENSATORS[self.default_compensator]()

    # ------------------------------------------------------------------ the loop
    def partition(self, p: ParamSet, ground_acc: np.ndarray, ideal: bool = False):
        """The partition of one run: numerical substructure, measured forces back.

        Parameters
        ----------
        p : ParamSet
        ground_acc : ndarray
            Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
        ideal : bool
            An ``--ideal`` run: with ``loading.ideal = "path"`` the numerical
            substructure carries the driven joints' mass (the holding forces
            leave their inertia out).
        """
        dt, _ = self.loop_steps(p)
        whole = self.whole_structure(p)
        s = self.numerical_structure(p)
        if ideal and p["loading.ideal"] == "path":
            M = np.array(s.M, dtype=float)
            M[np.ix_(self.dofs, self.dofs)] += self.interface_model(p).M
            s = LinearStructure(M, s.C, s.K, s.iota, s.dof_names)
        name = p["partition.integrator"]
        if name == "exact-linear":                      # the exact integrator, linear load hold
            integ = make_integrator("exact", s.M, s.C, s.K, dt, hold="linear")
        else:
            integ = make_integrator(name, s.M, s.C, s.K, dt)
        if self.n_channels == 1:
            ch = self.channels[0]
            return DisplacementInterfacePartition(s, whole.M @ whole.iota, integ, ground_acc,
                                                  ch.dof, ch.name, dissipation=whole.C)
        return MultiActuatorPartition(s, integ, self.dofs, self.ACTUATORS, whole.M @ whole.iota,
                                      ground_acc, [f"floor{i + 1}" for i in range(s.n_dof)])

    def assemble(self, p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
                 rng: np.random.Generator):
        """Partition and loading system of one run (see :mod:`vlab.labs`).

        Parameters
        ----------
        p : ParamSet
        ground_acc : ndarray
            Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
        compensator : Compensator, dict or MIMO controller
            On the actuators' command paths (ignored with ``ideal``):
            :func:`.loading.controller_set`.
        ideal : bool
        rng : numpy.random.Generator
        """
        n_steps = len(ground_acc) - 1
        ground_acc = self.analysis.applied_ground(self, p, ground_acc)
        partition = self.analysis.partition(self, p, ground_acc, ideal)
        models = {channel_value(p, ch, "model") for ch in self.channels}
        if len(models) > 1:
            raise InputError("actuator.model: the channels mix servo-hydraulic and pure-delay "
                             "actuators; allowed: one model for all channels")
        run = self.analysis.run_plant(self, p, ideal, rng)     # drawn before the sensor noise
        q = self.run_params(p, run)
        if ideal and p["loading.ideal"] == "path":
            loading = self.path_loading(q, run)
            loading.connect(partition)
            return partition, loading, self.analysis.run_report(self, p, run, ideal)
        if ideal:
            loading = self.prescribed(q, n_steps, run=run)
        elif models == {"pure-delay"}:
            own = self.analysis.pure_delay_loading(self, q, partition, ground_acc, n_steps)
            if own is not None:                         # the seed's (e.g. Lehigh's dampers)
                return partition, own, self.analysis.run_report(self, p, run, ideal)
            if self.devices and self.undriven:
                raise InputError("actuator.model=pure-delay: not offered on a lab whose devices act "
                                 "on [specimen] undriven joints; allowed: servo-hydraulic")
            loading = self.prescribed(q, n_steps, controller_set(self, q, compensator, run), rng,
                                      instability_monitor(p, partition), run)
        else:
            loading = ServoLoading(self.servo_rig(q, run), n_steps,
                                   self.analysis.controllers(self, q, compensator, run), rng,
                                   instability_monitor(p, partition))
        if getattr(loading, "devices", None):
            loading.devices.connect(partition)
        return partition, loading, self.analysis.run_report(self, p, run, ideal)

    def run_params(self, p: ParamSet, run: RunPlant) -> ParamSet:
        """``p`` with a run's values (:attr:`RunPlant.params`) applied.

        Parameters
        ----------
        p : ParamSet
        run : RunPlant
        """
        if not run.params:
            return p
        q = ParamSet(self.PARAMS)
        q.values = {**p.values, **run.params}
        return q

    def servo_rig(self, p: ParamSet, run: RunPlant = NOMINAL) -> ServoRig:
        """What the realistic loading system is built from: the file, each channel's servo.

        Parameters
        ----------
        p : ParamSet
            The run's values.
        run : RunPlant
            The run's edits of the specimen file and its recorded constants.
        """
        dt, dtp = self.loop_steps(p)
        spec = self.build_physical(p, run=run)
        if not p["loop.dt_physics_s"]:
            mjcf.check_option(spec, dtp, integrator_name(spec), str(self.specimen_path))
        specs = self.actuator_specs(p)
        rows, valves, table_servos = [], [], []
        for ch, hyd, k_h in zip(self.channels, specs, self.oil_column_stiffness(p)):
            servo = channel_value(p, ch, "servo")
            table_servos.append(None)
            if servo in ("proportional", "pid-dp"):
                rows.append(servo_row("proportional", float(channel_value(p, ch, "kp"))))
                valves.append(ServoValve(hyd, dt))
                if servo == "pid-dp":
                    from vlab.loading.servo import TableServo, TableServoSettings
                    table_servos[-1] = TableServo(TableServoSettings(
                        kp=float(channel_value(p, ch, "kp")), dp_gain=p["servo.dp_gain"],
                        dp_highpass_hz=p["servo.dp_highpass_hz"]), hyd, dt)
                continue
            b = self.benchmark_servo(p, ch, k_h)
            u_max, bits = float(p["daq.dac_limit_v"]), int(p["daq.dac_bits"])
            v_max = hyd.velocity_capacity_m_s
            rows.append(servo_row("benchmark", benchmark_gain(b["a1b0"], b["a2"], b["b2"], u_max,
                                                              v_max),
                                  b["gain"], u_max, 2 * u_max / 2 ** bits if bits else 0.0))
            valves.append(BenchmarkServoValve(b["b1"], b["b2"], b["a3"] / b["a2"], dt, u_max,
                                              v_max, hyd.force_capacity_n,
                                              orifice=p["servo.flow_law"] == "orifice"))
        devices = run_devices(self.devices, p)
        interface = self.interface_model(p, run) if self.devices else None
        if interface is not None and self.undriven:     # the devices act on every joint
            m = spec.compile()
            joints = tuple(m.joint(j).name for j in range(m.njnt))
            interface = SpecimenAtInterface(interface.M, interface.C, interface.K, joints,
                                            np.eye(len(joints)), interface.linear)
        seed_law = self.analysis.device_law(self, p) if devices else None
        a = self.analysis
        return ServoRig(spec, dt, dtp, integrator_name(spec), self.ACTUATORS,
                        tuple(ch.actuator for ch in self.channels), specs,
                        a.sensors(self, p, False), np.array(rows), valves, dict(run.record),
                        devices, interface,
                        None if seed_law is not None else self.law_design(p),
                        table_servos if any(t is not None for t in table_servos) else None,
                        seed_law, self.numerical_structure(p).n_dof,
                        lambda rng, n: a.device_noise(self, p, rng, n),
                        lambda sp: a.interlock(self, p, sp))

    def law_design(self, p: ParamSet):
        """What a regulated device law is designed on (:class:`.devices.LawDesign`), or None.

        Parameters
        ----------
        p : ParamSet
        """
        if not self.devices:
            return None
        return LawDesign(self.whole_structure(p), tuple(self.dofs), self.loop_steps(p)[0],
                         dict(self.device_law))

    def benchmark_servo(self, p: ParamSet, ch: Channel, k_h: float) -> dict:
        """A benchmark-servo channel's ``gain, a1b0, a2, a3, b1, b2`` (``a2``: the file's ``k_h``).

        Parameters
        ----------
        p : ParamSet
        ch : Channel
        k_h : float
            The channel's oil-column stiffness in the specimen file, N/m.
        """
        out = {k: float(channel_value(p, ch, k)) for k in ("gain", "a1b0", "a2", "a3", "b1", "b2")}
        if out["a2"] == 0.0:
            out["a2"] = k_h
        elif abs(out["a2"] - k_h) > 1e-9 * k_h:
            raise InputError(f"{ch.key('a2')}={out['a2']:g} N/m: the benchmark servo's a2 is the "
                             f"oil column's stiffness; the specimen file's actuator "
                             f"{ch.actuator!r} has k_h = {k_h:g} N/m (allowed: 0 or {k_h:g})")
        return out

    def path_loading(self, p: ParamSet, run: RunPlant = NOMINAL):
        """Ideal actuators by the path rule (``loading.ideal = "path"``, :class:`.path.PathLoading`).

        Parameters
        ----------
        p : ParamSet
        run : RunPlant
            The run's edits of the specimen file.
        """
        from .path import PathLoading, PathSpecimen
        if any(ch.is_tendon for ch in self.channels):
            raise InputError("loading.ideal=path: every channel must be on a joint (the path "
                             "drives joints); allowed with tendon channels: inverse")
        dt, dtp = self.loop_steps(p)
        spec = self.build_physical(p, ideal=True, run=run)
        devices = run_devices(self.devices, p)
        law = self.analysis.device_law(self, p) if devices else None
        sp = PathSpecimen(spec, dt, dtp, integrator_name(spec),
                          [ch.coordinate for ch in self.channels], devices,
                          None if law is not None or not devices else self.law_design(p), law)
        return PathLoading(sp, self.ACTUATORS)

    def prescribed(self, p: ParamSet, n_steps: int, controllers=None, rng=None, monitor=None,
                   run: RunPlant = NOMINAL) -> PrescribedLoading:
        """Ideal (no ``controllers``) or pure-delay actuators on the specimen (:class:`PrescribedLoading`).

        Parameters
        ----------
        p : ParamSet
        n_steps : int
        controllers : ControllerSet, optional
            Pure delay: the channels' compensation (None: ``--ideal``).
        rng : numpy.random.Generator, optional
            Pure delay: sensor noise.
        monitor : InstabilityMonitor, optional
        run : RunPlant
            The run's edits of the specimen file and its recorded constants.
        """
        dt = self.loop_steps(p)[0]
        model = self.interface_model(p, run)
        spec = self.build_physical(p, ideal=True, run=run)
        strokes = [channel_value(p, ch, "stroke") for ch in self.channels]
        if controllers is None:
            return PrescribedLoading(spec, dt, model.joints, model.T, self.ACTUATORS, n_steps,
                                     strokes=strokes if run.ideal_strokes else None,
                                     constants=dict(run.record),
                                     devices=run_devices(self.devices, p),
                                     design=self.law_design(p))
        noise = [[channel_value(p, ch, "lvdt_noise"), channel_value(p, ch, "force_noise")]
                 for ch in self.channels]
        delays = {channel_value(p, ch, "delay_ms") for ch in self.channels}
        if len(delays) > 1:
            raise InputError(f"actuator.delay_ms: the pure-delay channels have different delays "
                             f"({', '.join(f'{d:g}' for d in sorted(delays))} ms); allowed: one "
                             f"delay for all channels")
        return PrescribedLoading(spec, dt, model.joints, model.T, self.ACTUATORS, n_steps,
                                 controllers, delays.pop() * 1e-3, rng, noise, strokes, monitor,
                                 dict(run.record), run_devices(self.devices, p),
                                 self.law_design(p))

    def structure_info(self, p: ParamSet) -> dict:
        """The report's ``structure``: modes, the specimen as read from its MJCF, the channels.

        Parameters
        ----------
        p : ParamSet
        """
        sm = self.interface_model(p)
        out = {"modes_hz": [round(float(f), 6) for f in self.modes_hz(p)]}
        if self.shorthand:
            m, c, k = self.specimen_linear(p)
            out["specimen"] = {"mass_kg": m, "damping_n_s_m": c, "stiffness_n_m": k}
            out["dof"] = self.channels[0].dof + 1
        else:
            out["specimen"] = {"coordinates": [ch.coordinate for ch in self.channels],
                               "mass_kg": sm.M.tolist(), "damping_n_s_m": sm.C.tolist(),
                               "stiffness_n_m": sm.K.tolist()}
            out["channels"] = {ch.name: {"tendon" if ch.is_tendon else "joint": ch.coordinate,
                                         "actuator": ch.actuator, "dof": ch.dof + 1}
                               for ch in self.channels}
        if not sm.linear:
            out["reference"] = ("linearised: the specimen file is not linear (hinge joints, "
                                "joint limits or equality constraints); the reference is its "
                                "tangent model at rest")
        if self.devices:
            out["devices"] = {d.name: {"type": "mr-damper",
                                       "tendon" if d.is_tendon else "joint": d.coordinate,
                                       "law": d.law} for d in run_devices(self.devices, p)}
            out["reference"] = ("without devices: the reference is the linear whole structure; "
                                "the devices' forces (" + ", ".join(d.name for d in self.devices)
                                + ") are left out of it")
        return out

    def add_outputs(self, p: ParamSet, record, ground_acc: np.ndarray) -> None:
        """The outputs of the run (:meth:`SeedAnalysis.add_outputs`; default :meth:`kind_add_outputs`).

        Parameters
        ----------
        p : ParamSet
        record : Record
        ground_acc : ndarray
            Target ground acceleration, samples at t = 0 … the last step.
        """
        self.analysis.add_outputs(self, p, record, ground_acc)

    def kind_add_outputs(self, p: ParamSet, record, ground_acc: np.ndarray) -> None:
        """Hybrid floors (numerical DOFs) and the exact reference of the whole structure.

        Parameters
        ----------
        p : ParamSet
        record : Record
        ground_acc : ndarray
            Target ground acceleration, samples at t = 0 … the last step.
        """
        a_g = record["ground_acc"]
        disp = "rel_disp" if self.n_channels == 1 else "disp"
        num = self.numerical_structure(p)
        for i in range(num.n_dof):
            record.add(f"hybrid.floor{i + 1}.disp", record[f"comp.floor{i + 1}.{disp}"])
            record.add(f"hybrid.floor{i + 1}.abs_acc",
                       record[f"comp.floor{i + 1}.rel_acc"] + num.iota[i] * a_g)
        x, _v, a_abs = simulate_linear(self.analysis.reference_structure(self, p, record),
                                       ground_acc, self.loop_steps(p)[0])
        for prefix in ("reference", "reference_target"):  # the numerical side applies ü_g exactly
            for i in range(num.n_dof):
                record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
                record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])

    def extra_report(self, p: ParamSet, record, ideal: bool) -> dict:
        """The seed analysis's report sections (:meth:`SeedAnalysis.extra_report`; default none)."""
        return self.analysis.extra_report(self, p, record, ideal)

    # ------------------------------------------------------------------ before lab time
    def plan_demands(self, p: ParamSet, ground: np.ndarray, dt: float):
        """Stroke, velocity, force and oil-flow demands per channel (:mod:`.planning`)."""
        return self.analysis.plan_demands(self, p, ground, dt)

    def site_interface(self, p: ParamSet):
        """The channels' DOFs as ``vlab serve`` exposes them (:mod:`.planning`)."""
        return self.analysis.site_interface(self, p)

    def identify(self, p: ParamSet, seed=None) -> dict:
        """Virtual identification of the closed servo loops with the specimen on (:mod:`.planning`)."""
        return self.analysis.identify(self, p, seed)

    def stability(self, p: ParamSet, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """Critical delay of the partition against the loop's measured delay (:mod:`.planning`)."""
        return self.analysis.stability(self, p, compensator, seed, n_samples, scheduler)


#: the name of the first version's class
GenericDisplacementLab = DisplacementLab


def _source(path: Path, doc: dict) -> str:
    head = doc.get("lab", {})
    given = head.get("source") if isinstance(head, dict) else None
    return given if isinstance(given, str) and given.strip() else f"lab file {path}"


def preset_from_lab_file(path: Path, doc: dict):
    """The :class:`~vlab.labs.Preset` of a ``kind = "displacement"`` lab file.

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    """
    from vlab.controllers.library import COMPENSATORS
    from vlab.labfile import preset_defaults
    from vlab.labs import Preset
    lab = DisplacementLab(path, doc)
    comps = dict(COMPENSATORS)
    comps.update({c.name: c for c in lab.analysis.compensators(lab)})
    defaults = preset_defaults(path, doc, comps, "a displacement-partition lab")
    lab.default_compensator = defaults["default_compensator"]
    names = lab.ACTUATORS
    lab.preset = Preset(
        partition="displacement", source=_source(path, doc),
        params=lab.PARAMS, actuators=names,
        sensors=tuple(f"{ch}.{s}" for ch in names for s in ("lvdt", "load_cell")),
        outputs=lab.OUTPUTS, compensators=comps, kind=lab, compensated_channels=names,
        mimo_channels=names if len(names) > 1 else (), **defaults)
    return lab.preset
