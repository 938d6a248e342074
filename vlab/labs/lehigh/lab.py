"""The Lehigh lab.

One class serving both cases (lehigh-3story, lehigh-9story) through the lab protocol.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from vlab.controllers.mimo import MimoPlantModel
from vlab.devices.damper_control import AccelerationPrefilter, make_damper_law
from vlab.devices.mr_damper import CurrentDriver, MRDamper, SpencerParameters
from vlab.hybrid.structure import modal_damping
from vlab.linearisation import linearise
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.sensors import Sensor
from vlab import mjcf, params
from vlab.params import Param, ParamSet

from . import benchmark9
from .parameters import (ACTUATORS, CASE1_C, CASE1_K, CASE1_MASS, CASE2_DAMPING, CASE2_DBF_SHARE,
                         CASE2_MASS, CASE2_UPPER_K, CASE_3STORY, CASE_9STORY, Case,
                         KN, K_FRAME, N_DBF_FLOORS, _params)
from .structure import WholeStructure, _chain, frame_storey_stiffness
from .compensation import mimo_plant
from .commissioning import (_hardware_items, _identification, _params_of, _regulator,
                            _servo_identification, identification_damper_command)
from .analysis import evaluation_criteria


class LehighLab:
    """The model of seed 002 for one of its two cases (its structure, specimen, commissioning).

    Not a lab kind: the presets are lab files of the displacement kind whose
    analysis (:class:`~vlab.labs.lehigh.seed_analysis.LehighAnalysis`) calls this
    code with the run's values (:meth:`~.seed_analysis.LehighAnalysis.lehigh_params`).

    Parameters
    ----------
    case : Case
        :data:`CASE_3STORY` or :data:`CASE_9STORY`.
    """

    def __init__(self, case: Case) -> None:
        self.case = case
        self.PARAMS = _params(case) + (
            Param("specimen.file", "", "-", f"MJCF of the physical half (empty: vlab/assets/"
                  f"{case.id}.xml); what it says is the specimen"),)
        self.ACTUATORS = ACTUATORS
        nd = len(case.damper_floors)
        self.OUTPUTS = tuple([f"floor{i}.{q}" for i in range(1, case.n_floors + 1)
                              for q in ("disp", "abs_acc")] + [f"damper{j}.force" for j in range(1, nd + 1)])
        self.n_dampers = nd
        self.specimen_files = {"specimen.file": f"{case.id}.xml"}

    # ------------------------------------------------------------------ models
    def dbf_matrices(self, p: ParamSet, k_frame: np.ndarray | None = None,
                     k_brace: np.ndarray | None = None):
        """M, C, K of the physical DBF over its floors and bracing DOFs (dampers removed).

        Parameters
        ----------
        p : ParamSet
        k_frame : ndarray, optional
            Frame stiffness to use (default: the true :data:`K_FRAME`), N/m.
        k_brace : ndarray, optional
            Bracing stiffnesses, N/m (default: the parameters).

        Returns
        -------
        M, C, K : ndarray, shape (3 + n_dampers, 3 + n_dampers)
        """
        nd = self.n_dampers
        n = N_DBF_FLOORS + nd
        kb = self.brace_stiffness(p) if k_brace is None else np.asarray(k_brace, float)
        kf = K_FRAME if k_frame is None else np.asarray(k_frame, float)
        m = np.diag([p["dbf.floor_mass"]] * N_DBF_FLOORS + [p["dbf.brace_mass"]] * nd)
        k = np.zeros((n, n))
        k[:3, :3] = kf
        for j, fl in enumerate(self.case.damper_floors):
            b, f = N_DBF_FLOORS + j, fl - 1
            k[f, f] += kb[j]
            k[b, b] += kb[j]
            k[f, b] -= kb[j]
            k[b, f] -= kb[j]
        c = modal_damping(m, k, p["dbf.damping_ratio"])
        return m, c, k

    def specimen_matrices(self, p: ParamSet):
        """M, C, K of the physical DBF as the specimen file says (floors, then bracing DOFs).

        Linearised from the compiled specimen (:func:`vlab.linearisation.linearise`:
        the joint-space mass, and the joints' and fixed tendons' springs and
        dampers), so that an edit of the file changes the reference with the
        physical half. For the shipped file it equals :meth:`dbf_matrices` to
        rounding (tests). Cached per hardware (the parameters and the file's
        content, as the commissioning is): a run's outputs and its reference
        ask for it twice, and building the specimen diffs two MJCF models.

        Parameters
        ----------
        p : ParamSet

        Returns
        -------
        M, C, K : ndarray
            Read-only.
        """
        return _specimen_matrices(self, _hardware_items(self, p))

    def brace_stiffness(self, p: ParamSet) -> np.ndarray:
        """Bracing stiffness of each damper's bracing, N/m."""
        allk = (p["dbf.brace1_stiffness"], p["dbf.brace2_stiffness"])
        return np.array([allk[fl - 1] for fl in self.case.damper_floors])

    def analytical(self, p: ParamSet, mass_factor: float | None = None):
        """Mass, damping, stiffness of the analytical floors, kg, N·s/m, N/m."""
        mf = p["structure.mass_factor"] if mass_factor is None else mass_factor
        if self.case.n_floors == 3:
            return np.diag(CASE1_MASS * mf), CASE1_C.copy(), CASE1_K.copy()
        if p["structure.model"] == "seed-matrices":
            return benchmark9.mass() * mf, benchmark9.damping(), benchmark9.stiffness()
        if p["structure.model"] == "seed-matrices-k11":
            return (benchmark9.mass() * mf, benchmark9.damping(),
                    benchmark9.stiffness(benchmark9.K11_ALTERNATIVE))
        ks = frame_storey_stiffness(K_FRAME) * (1.0 - CASE2_DBF_SHARE) / CASE2_DBF_SHARE
        k_a = _chain(np.concatenate([ks, CASE2_UPPER_K]))
        whole_m = np.diag(CASE2_MASS)
        whole_m[:3, :3] += np.eye(3) * p["dbf.floor_mass"]
        whole_k = k_a.copy()
        whole_k[:3, :3] += K_FRAME
        c_a = modal_damping(whole_m, whole_k, CASE2_DAMPING)
        return np.diag(CASE2_MASS * mf), c_a, k_a

    def whole(self, p: ParamSet, mass_factor: float | None = None,
              k_frame: np.ndarray | None = None, k_brace: np.ndarray | None = None) -> WholeStructure:
        """The whole structure (analytical + DBF), dampers removed.

        The DBF is the specimen file's (:meth:`specimen_matrices`) unless a frame
        or bracing stiffness is given (a model the lab identified).
        """
        nf, nd = self.case.n_floors, self.n_dampers
        n = nf + nd
        ma, ca, ka = self.analytical(p, mass_factor)
        if k_frame is None and k_brace is None:
            mp, cp, kp = self.specimen_matrices(p)
        else:
            mp, cp, kp = self.dbf_matrices(p, k_frame, k_brace)
        idx = list(range(N_DBF_FLOORS)) + [nf + j for j in range(nd)]
        mm, cc, kk = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        mm[:nf, :nf], cc[:nf, :nf], kk[:nf, :nf] = ma, ca, ka
        ix = np.ix_(idx, idx)
        mm[ix] += mp
        cc[ix] += cp
        kk[ix] += kp
        gamma = np.zeros((n, nd))
        stroke = np.zeros((nd, n))
        for j, fl in enumerate(self.case.damper_floors):
            gamma[nf + j, j] = 1.0
            stroke[j, nf + j] = 1.0
            if fl > 1:
                gamma[fl - 2, j] = -1.0
                stroke[j, fl - 2] = -1.0
        return WholeStructure(mm, 0.5 * (cc + cc.T), 0.5 * (kk + kk.T), np.ones(n), gamma, nf, stroke)

    def damper(self, p: ParamSet) -> MRDamper:
        """A new MR damper with the lab's driver and coil."""
        drv = CurrentDriver(time_constant_s=p["damper.driver_time_constant_s"],
                            resistance_ohm=p["damper.coil_resistance_ohm"],
                            inductance_h=p["damper.coil_inductance_h"],
                            saturable_inductance_h=p["damper.coil_saturable_inductance_h"],
                            saturation_current_a=p["damper.coil_saturation_current_a"])
        return MRDamper(SpencerParameters(), drv)

    # ---------------------------------------------------------------- protocol
    def loop_steps(self, p: ParamSet) -> tuple[float, float]:
        """Control step and physics step (automatic: eight substeps), s."""
        return params.loop_steps(p, 8)

    def actuator_specs(self, p: ParamSet) -> tuple:
        """The three actuators (identical)."""
        spec = HydraulicActuatorSpec(piston_area_m2=p["actuator.piston_area"],
                                     oil_volume_m3=p["actuator.oil_volume"],
                                     bulk_modulus_pa=p["hydraulics.bulk_modulus"],
                                     supply_pressure_pa=p["hydraulics.supply_pressure"],
                                     rated_flow_m3_s=p["actuator.rated_flow"],
                                     valve_time_constant_s=p["actuator.valve_time_constant"],
                                     leakage_m3_s_pa=2e-12, stroke_m=p["actuator.stroke"])
        return (spec, spec, spec)

    def build_physical(self, p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
        """The physical half: the specimen file, edited by ``--set``.

        Realistic: the file (``specimen.file``, default ``vlab/assets/<case>.xml``)
        with what the parameters change written into it; ideal: the design
        without the actuators with the file's values of its elements
        (:func:`vlab.mjcf.specimen_model`).

        Parameters
        ----------
        p : ParamSet
        ideal : bool
            Without the actuators (the ideal loading system).
        """
        p0 = ParamSet(self.PARAMS)
        return mjcf.specimen_model(self.design_physical, p, p0,
                                   mjcf.specimen_file(p, f"{self.case.id}.xml"),
                                   variant=(ideal,), shipped_variant=(False,),
                                   option=(self.loop_steps(p)[1], "euler"),
                                   default_option=(self.loop_steps(p0)[1], "euler"))

    def design_physical(self, p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
        """The DBF, its bracings and (realistic) the three actuators, built with MjSpec.

        Every floor and bracing DOF is a slide joint of its own body on the
        world (joint position = displacement relative to the strong floor).
        The frame's condensed stiffness and the DBF's damping matrix are fixed
        tendons along their eigenvectors (exact for any symmetric matrix); each
        bracing is a two-joint tendon spring; each damper's stroke is a fixed
        tendon (bracing DOF minus the floor below) read by a sensor. The MR
        damper forces are applied by :class:`DamperSpecimen`.
        """
        spec = mujoco.MjSpec()
        spec.modelname = self.case.id + ("-ideal" if ideal else "")
        slide, box = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtGeom.mjGEOM_BOX
        cap, cyl = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER
        S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
        h = 8.38 / 3
        half_w = 4.57 / 2
        world = spec.worldbody
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[8, 4, 0.1], rgba=[0.85, 0.85, 0.85, 1],
                       contype=0, conaffinity=0)
        world.add_geom(name="reaction_wall", type=box, size=[0.5, 1.5, 5.0], pos=[-4.5, 0, 5.0],
                       rgba=[0.55, 0.55, 0.5, 1], contype=0, conaffinity=0)
        for sx in (-half_w, half_w):
            world.add_geom(type=box, size=[0.3, 0.4, 0.05], pos=[sx, 0, 0.05], rgba=[0.3, 0.3, 0.3, 1],
                           contype=0, conaffinity=0)
        m, c, k = self.dbf_matrices(p)
        for i in range(1, N_DBF_FLOORS + 1):
            fb = world.add_body(name=f"floor{i}", pos=[0, 0, h * i])
            fb.add_joint(name=f"floor{i}", type=slide, axis=[1, 0, 0])
            fb.add_geom(name=f"beam{i}", type=box, size=[half_w + 0.15, 0.15, 0.13],
                        mass=p["dbf.floor_mass"], rgba=[0.25, 0.4, 0.65, 1], contype=0, conaffinity=0)
            for sx in (-half_w, half_w):
                fb.add_geom(type=box, size=[0.1, 0.1, h / 2], pos=[sx, 0, -h / 2], mass=0.0,
                            rgba=[0.2, 0.3, 0.5, 1], contype=0, conaffinity=0)
            fb.add_site(name=f"floor{i}_acc")
            spec.add_sensor(name=f"floor{i}_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                            objname=f"floor{i}")
            spec.add_sensor(name=f"floor{i}_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                            objname=f"floor{i}_acc")
            if not ideal:
                fb.add_geom(type=cyl, size=[0.18, 0, 0], fromto=[-4.0, 0, 0, -half_w - 0.15, 0, 0],
                            mass=0.0, rgba=[0.7, 0.7, 0.75, 1], contype=0, conaffinity=0)
        for j, fl in enumerate(self.case.damper_floors):
            bb = world.add_body(name=f"brace{fl}", pos=[0, 0, h * (fl - 1) + 0.45])
            bb.add_joint(name=f"brace{fl}", type=slide, axis=[1, 0, 0])
            bb.add_geom(type=box, size=[0.25, 0.2, 0.12], mass=p["dbf.brace_mass"],
                        rgba=[0.8, 0.5, 0.2, 1], contype=0, conaffinity=0)
            for sx in (-half_w + 0.2, half_w - 0.2):
                bb.add_geom(type=cap, size=[0.06, 0, 0], fromto=[0, 0, 0, sx, 0, h - 0.45 - 0.13],
                            mass=0.0, rgba=[0.6, 0.6, 0.2, 1], contype=0, conaffinity=0)
            bb.add_geom(name=f"damper{j + 1}", type=cyl, size=[0.12, 0, 0],
                        fromto=[-1.6, 0, 0, -0.25, 0, 0], mass=0.0, rgba=[0.75, 0.2, 0.2, 1],
                        contype=0, conaffinity=0)
        joints = [f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)] + \
                 [f"brace{fl}" for fl in self.case.damper_floors]
        lam, phi = np.linalg.eigh(K_FRAME)
        for q in range(3):
            t = spec.add_tendon(name=f"frame_k{q + 1}")
            for i in range(3):
                if abs(phi[i, q]) > 0:
                    t.wrap_joint(joints[i], float(phi[i, q]))
            t.stiffness = [float(lam[q]), 0.0, 0.0]
            t.springlength = [0.0, 0.0]
        kb = self.brace_stiffness(p)
        for j, fl in enumerate(self.case.damper_floors):
            t = spec.add_tendon(name=f"brace{fl}_spring")
            t.wrap_joint(f"floor{fl}", 1.0)
            t.wrap_joint(f"brace{fl}", -1.0)
            t.stiffness = [float(kb[j]), 0.0, 0.0]
            t.springlength = [0.0, 0.0]
            s = spec.add_tendon(name=f"damper{j + 1}_stroke")
            s.wrap_joint(f"brace{fl}", 1.0)
            if fl > 1:
                s.wrap_joint(f"floor{fl - 1}", -1.0)
            spec.add_sensor(name=f"damper{j + 1}_lvdt", type=S.mjSENS_TENDONPOS,
                            objtype=OBJ.mjOBJ_TENDON, objname=f"damper{j + 1}_stroke")
        mu, psi = np.linalg.eigh(c)
        for q in range(len(mu)):
            if mu[q] <= 1e-9 * mu.max():
                continue
            t = spec.add_tendon(name=f"dbf_c{q + 1}")
            for i in range(len(joints)):
                if abs(psi[i, q]) > 1e-14:
                    t.wrap_joint(joints[i], float(psi[i, q]))
            t.damping = [float(mu[q]), 0.0, 0.0]
        if not ideal:
            for i, act in enumerate(self.actuator_specs(p)):
                act.add_to_spec(spec, ACTUATORS[i], f"floor{i + 1}", on_tendon=False)
                spec.add_sensor(name=f"act{i + 1}_force", type=S.mjSENS_ACTUATORFRC,
                                objtype=OBJ.mjOBJ_ACTUATOR, objname=ACTUATORS[i])
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        return spec

    def sensors(self, p: ParamSet, ideal: bool) -> list[Sensor]:
        """DAQ channels read from MuJoCo (the damper force and current are read from the damper)."""
        bits = p["sensors.adc_bits"]
        res = (lambda span: 0.0 if ideal else 2.0 * span / 2 ** bits)
        out = [Sensor(f"act{i}.lvdt", f"floor{i}_lvdt", unit="m", noise_rms=p["sensors.lvdt_noise"],
                      resolution=res(p["actuator.stroke"])) for i in range(1, 4)]
        if not ideal:
            cap = self.actuator_specs(p)[0].force_capacity_n
            out += [Sensor(f"act{i}.load_cell", f"act{i}_force", unit="N",
                           noise_rms=p["sensors.force_noise"], resolution=res(cap)) for i in range(1, 4)]
        out += [Sensor(f"damper{j}.lvdt", f"damper{j}_lvdt", unit="m", noise_rms=p["sensors.lvdt_noise"],
                       resolution=res(0.15)) for j in range(1, self.n_dampers + 1)]
        return out

    # ------------------------------------------------------------- identification
    def identification(self, p: ParamSet) -> dict:
        """Frame stiffness, bracing stiffnesses and the MIMO servo model (cached per hardware)."""
        return _identification(self, _hardware_items(self, p))

    def servo_identification(self, p: ParamSet):
        """``(freq_hz, G_du (nf, 3, 3), coherence (nf, 3))`` identified on the set-up (cached)."""
        return _servo_identification(self, _hardware_items(self, p), identification_damper_command(p))

    def plant_model(self, p: ParamSet) -> MimoPlantModel:
        """The identified model of the three actuators that a MIMO controller's ``reset`` gets."""
        dt, _ = self.loop_steps(p)
        f, h, coh = self.servo_identification(p)
        return mimo_plant(p, f, h, coh, dt)

    def damper_law(self, p: ParamSet):
        """The damper command law of ``damper.control``, designed on the nominal-mass model."""
        name = p["damper.control"]
        reg = None
        if name in ("clipped-optimal", "overdriven-clipped-optimal"):
            reg = _regulator(self, _hardware_items(self, p), name, p["damper.q_coc"] if
                             name == "clipped-optimal" else p["damper.q_odcoc"],
                             p["damper.design_model"], p["damper.design_ground_rms"],
                             p["damper.design_sensor_noise"],
                             p["structure.model"] if "structure.model" in p.declared else None).copy()
        dt, _ = self.loop_steps(p)
        pre = AccelerationPrefilter(self.case.n_floors, p["damper.acc_filter_hz"], dt)
        return make_damper_law(name, reg, p["damper.v_max"], p["damper.v_overdrive"],
                               p["damper.v_backdrive"],
                               i_on=p["damper.v_max"] * CurrentDriver().gain_a_per_v, prefilter=pre)

    # ----------------------------------------------------------------- running
    def applied_ground(self, p: ParamSet, ground_acc: np.ndarray, dt: float) -> np.ndarray:
        """The ground acceleration actually applied: intensity and time scale, m/s²."""
        g = np.asarray(ground_acc, float) * p["motion.intensity"]
        s = p["motion.time_scale"]
        if s != 1.0:
            t = np.arange(g.size) * dt
            g = np.interp(t / s, t, g, left=0.0, right=0.0)
        return g

    def extra_report(self, p: ParamSet, record, ideal: bool) -> dict:
        """J1–J8 of the hybrid run and of its reference, both against the uncontrolled structure."""
        nf, nd = self.case.n_floors, self.n_dampers
        h = p["structure.storey_height"]

        def cols(prefix, what):
            return np.column_stack([record[f"{prefix}.floor{i}.{what}"] for i in range(1, nf + 1)])

        unc = (cols("uncontrolled", "disp"), cols("uncontrolled", "abs_acc"))
        out = {}
        for key, prefix in (("criteria", "hybrid"), ("criteria_reference", "reference")):
            forces = np.column_stack([record[f"{prefix}.damper{j}.force"] for j in range(1, nd + 1)])
            out[key] = evaluation_criteria(cols(prefix, "disp"), cols(prefix, "abs_acc"), forces,
                                           unc[0], unc[1], h)
        drift = np.diff(np.column_stack([np.zeros(record.n), cols("hybrid", "disp")]), axis=1)
        peak = float(np.max(np.abs(drift))) if record.n else 0.0
        out["drift"] = {"peak_m": round(peak, 5), "peak_pct_of_storey_height": round(100 * peak / h, 3),
                        "limit_m": p["limits.drift"], "within_limit": bool(peak <= p["limits.drift"])}
        out["damper"] = {f"damper{j}": {
            "peak_force_kN": round(float(np.max(np.abs(record[f"hybrid.damper{j}.force"]))) / KN, 2),
            "peak_current_a": round(float(np.max(np.abs(record[f"damper{j}.current"]))), 3)}
            for j in range(1, nd + 1)}
        return out

    # ------------------------------------------------------------------ before lab time
    def plan_demands(self, p: ParamSet, ground: np.ndarray, dt: float):
        """Actuator and storey-drift demands for ``vlab plan`` (:mod:`vlab.labs.lehigh.planning`)."""
        from .planning import plan_demands
        return plan_demands(self, p, ground, dt)

    def identify(self, p: ParamSet, seed=None) -> dict:
        """The 3 × 3 servo transfer matrix with the specimen on (:func:`.planning.identify`)."""
        from .planning import identify
        return identify(self, p, seed)

    def stability(self, p: ParamSet, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """Critical delay of the three-actuator partition (:func:`.planning.stability`)."""
        from .planning import stability
        return stability(self, p, compensator, seed, n_samples, scheduler)

    def site_interface(self, p: ParamSet):
        """The three DBF floors as ``vlab serve`` exposes them (:mod:`vlab.labs.lehigh.interface`)."""
        from .interface import site_interface
        return site_interface(self, p)


@functools.lru_cache(maxsize=8)
def _specimen_matrices(lab: LehighLab, items: tuple):
    model = lab.build_physical(_params_of(lab, items), ideal=True).compile()
    joints = ([f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)]
              + [f"brace{fl}" for fl in lab.case.damper_floors])
    out = linearise(model, joints)
    for a in out:
        a.setflags(write=False)
    return out


LEHIGH_3STORY = LehighLab(CASE_3STORY)
LEHIGH_9STORY = LehighLab(CASE_9STORY)


def preset_3story():
    """The lehigh-3story :class:`~vlab.labs.Preset`: its lab file (``lab.toml``, displacement kind)."""
    from vlab.labfile import load_lab_file
    from vlab.labs import shipped_lab_file
    return load_lab_file(shipped_lab_file("lehigh-3story"))


def preset_9story():
    """The lehigh-9story :class:`~vlab.labs.Preset`: its lab file (``lab.toml``, displacement kind)."""
    from vlab.labfile import load_lab_file
    from vlab.labs import shipped_lab_file
    return load_lab_file(shipped_lab_file("lehigh-9story"))
