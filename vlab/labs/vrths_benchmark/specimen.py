"""The physical half of vrths-benchmark.

The specimen on its actuator (MJCF), the servo valve and the bare set-up.
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab import mjcf
from vlab.labs.displacement.loading import ControllerSet, ServoLoading, ServoRig
from vlab.labs.displacement.servo import BenchmarkServoValve, benchmark_gain, servo_row
from vlab.linearisation import linearise
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.sensors import Sensor
from vlab.params import ParamSet

from .parameters import ACTUATORS, PARAMS, SPECIMEN_FILE, loop_steps
from .plant import PlantParameters, nominal_plant


def _hydraulic_spec(p: ParamSet, pp: PlantParameters) -> HydraulicActuatorSpec:
    area = p["actuator.force_limit"] / p["hydraulics.supply_pressure"]
    beta = p["hydraulics.bulk_modulus"]
    return HydraulicActuatorSpec(
        piston_area_m2=area,
        oil_volume_m3=4.0 * beta * area * area / pp.a2,
        bulk_modulus_pa=beta,
        supply_pressure_pa=p["hydraulics.supply_pressure"],
        rated_flow_m3_s=p["actuator.velocity_limit"] * area,
        valve_time_constant_s=pp.b1 / pp.b2,  # first-order equivalent (not used)
        leakage_m3_s_pa=pp.a3 * area * area / pp.a2,
        stroke_m=p["actuator.stroke"],
        voltage_limit_v=p["daq.dac_limit_v"])


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec]:
    """The actuator at the nominal plant (capacities for the report's ``limits``).

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    """
    return (_hydraulic_spec(p, nominal_plant(p)),)


def servo_gain(p: ParamSet, pp: PlantParameters) -> float:
    """Proportional gain of the servo-controller, V/m: ``a1β0·u_max/(a2·v_max·β2)``.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters (``daq.dac_limit_v``, ``actuator.velocity_limit``).
    pp : PlantParameters
        The plant.
    """
    return benchmark_gain(pp.a1b0, pp.a2, pp.b2, p["daq.dac_limit_v"], p["actuator.velocity_limit"])


def build_physical(p: ParamSet, ideal: bool = False, plant: PlantParameters | None = None
                   ) -> mujoco.MjSpec:
    """The MuJoCo model of the physical half: the specimen file, edited by ``--set``.

    Realistic: the file (``specimen.file``, default ``vlab/assets/vrths-benchmark.xml``)
    with what the parameters (and a drawn plant) change written into it; ideal:
    the specimen alone with the file's values of its elements
    (:func:`vlab.mjcf.specimen_model`).

    Parameters
    ----------
    p : ParamSet
    ideal : bool
        The specimen alone (an ideal or pure-delay actuator imposes its motion).
    plant : PlantParameters, optional
        Drawn plant (default: nominal).
    """
    p0 = ParamSet(PARAMS)
    return mjcf.specimen_model(design_physical, p, p0, mjcf.specimen_file(p, SPECIMEN_FILE),
                               variant=(ideal,), shipped_variant=(False,), extra=(plant,),
                               option=(loop_steps(p)[1], "implicitfast"),
                               default_option=(loop_steps(p0)[1], "implicitfast"))


def design_physical(p: ParamSet, ideal: bool = False, plant: PlantParameters | None = None
                    ) -> mujoco.MjSpec:
    """The design of the physical half, built with MjSpec (``vlab/assets/vrths-benchmark.xml``).

    A reaction wall, the actuator's cylinder, the specimen (one body on a slide
    joint with the spring ``k_e`` and dashpot ``c_e``, mass ``m_e``, the rod
    fixed to it) and — unless ``ideal`` — the oil column as an integrator
    actuator on the joint. Sensors: ``lvdt`` (joint position) and
    ``load_cell`` (oil-column force).

    Parameters
    ----------
    p : ParamSet
    ideal : bool
        The specimen alone (an ideal or pure-delay actuator imposes its motion).
    plant : PlantParameters, optional
        Drawn plant (default: nominal).
    """
    pp = plant or nominal_plant(p)
    spec = mujoco.MjSpec()
    spec.modelname = "vrths-benchmark" + ("-ideal" if ideal else "")
    box, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.5, 1.0, 0.1],
                   rgba=[0.85, 0.85, 0.85, 1], contype=0, conaffinity=0)
    world.add_geom(name="reaction_wall", type=box, size=[0.05, 0.3, 0.35], pos=[-0.75, 0, 0.35],
                   rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    world.add_geom(name="specimen_support", type=box, size=[0.05, 0.3, 0.35], pos=[0.55, 0, 0.35],
                   rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    world.add_geom(name="cylinder", type=cyl, size=[0.06, 0, 0], fromto=[-0.7, 0, 0.3, -0.3, 0, 0.3],
                   rgba=[0.25, 0.35, 0.55, 1], contype=0, conaffinity=0)
    body = world.add_body(name="specimen", pos=[0.0, 0, 0.3])
    body.add_joint(name="specimen", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                   stiffness=pp.k_e, damping=pp.c_e)
    body.add_geom(name="specimen_block", type=box, size=[0.08, 0.08, 0.08], mass=pp.m_e,
                  rgba=[0.75, 0.55, 0.3, 1], contype=0, conaffinity=0)
    body.add_geom(name="rod", type=cyl, size=[0.015, 0, 0], fromto=[-0.4, 0, 0, -0.08, 0, 0],
                  mass=0.0, rgba=[0.7, 0.7, 0.75, 1], contype=0, conaffinity=0)
    body.add_geom(name="spring", type=cyl, size=[0.02, 0, 0], fromto=[0.08, 0, 0, 0.5, 0, 0],
                  mass=0.0, rgba=[0.2, 0.6, 0.3, 1], contype=0, conaffinity=0)
    spec.add_sensor(name="lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="specimen")
    if ideal:
        return spec
    _hydraulic_spec(p, pp).add_to_spec(spec, "actuator", "specimen", on_tendon=False)
    spec.add_sensor(name="load_cell", type=S.mjSENS_ACTUATORFRC, objtype=OBJ.mjOBJ_ACTUATOR,
                    objname="actuator")
    return spec


def built_specimen(model: mujoco.MjModel) -> tuple[float, float, float]:
    """Mass (kg), damping (N·s/m) and stiffness (N/m) of the specimen as built.

    Read from the compiled physical half (the specimen file with the
    parameters' edits and, under uncertainty, the drawn plant): the joint-space
    mass, damping and stiffness of joint ``specimen``
    (:func:`vlab.linearisation.linearise`; the oil column is an actuator, not
    part of the specimen).

    Parameters
    ----------
    model : mujoco.MjModel
    """
    m, c, k = linearise(model, ["specimen"])
    return float(m[0, 0]), float(c[0, 0]), float(k[0, 0])


def servo_rig(p: ParamSet, pp: PlantParameters) -> ServoRig:
    """The benchmark's actuator as a displacement-kind channel (:class:`~vlab.labs.displacement.loading.ServoRig`).

    One channel ``actuator``: the benchmark servo (:mod:`vlab.labs.displacement.servo`:
    ``K_p`` of :func:`servo_gain`, the reference gain, the D/A range and
    ``daq.bits``), the second-order spool of ``β1, β2`` and the leakage
    ``a3/a2``, LVDT and load cell quantised to ``daq.bits`` over the stroke and
    the force capacity; the specimen as built is recorded
    (``specimen.stiffness`` N/m, ``specimen.damping`` N·s/m, ``specimen.mass`` kg).

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
        The plant built (nominal or drawn).
    """
    dt, dtp = loop_steps(p)
    spec = build_physical(p, False, pp)
    m_e, c_e, k_e = built_specimen(spec.compile())
    hyd = _hydraulic_spec(p, pp)
    bits = int(p["daq.bits"])
    stroke, fcap = p["actuator.stroke"], hyd.force_capacity_n
    sensors = [Sensor("actuator.lvdt", "lvdt", unit="m", noise_rms=p["sensors.lvdt_noise"],
                      resolution=2 * stroke / 2 ** bits),
               Sensor("actuator.load_cell", "load_cell", unit="N",
                      noise_rms=p["sensors.force_noise"], resolution=2 * fcap / 2 ** bits)]
    u_max = float(p["daq.dac_limit_v"])
    row = servo_row("benchmark", servo_gain(p, pp), pp.gain, u_max, 2 * u_max / 2 ** bits)
    valve = BenchmarkServoValve(pp.b1, pp.b2, pp.a3 / pp.a2, dt, u_max,
                                p["actuator.velocity_limit"], fcap,
                                orifice=p["hydraulics.flow_law"] == "orifice")
    return ServoRig(spec, dt, dtp, "implicitfast", ACTUATORS, ("actuator",), (hyd,), sensors,
                    row[None, :], [valve],
                    {"specimen.stiffness": k_e, "specimen.damping": c_e, "specimen.mass": m_e})


class ServoHydraulicSetup:
    """The benchmark's actuator with the specimen attached, driven open loop (commissioning).

    The displacement kind's loading system of :func:`servo_rig` without a
    compensator: :meth:`command` runs the servo-controller, D/A and valve,
    after ``specimen.advance()`` :meth:`read` samples the LVDT and load cell.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
        The plant built (nominal or drawn).
    n_steps : int
        Steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, p: ParamSet, pp: PlantParameters, n_steps: int,
                 rng: np.random.Generator):
        from vlab.controllers.base import Compensator
        self.loading = ServoLoading(servo_rig(p, pp), n_steps,
                                    ControllerSet(ACTUATORS, siso=[Compensator()]), rng)
        self.specimen = self.loading.specimen
        self._command = np.zeros(1)

    @property
    def x_meas(self) -> float:
        """Last LVDT reading, m."""
        return float(self.loading.x_meas[0])

    def command(self, x_c: float) -> None:
        """Servo-controller, D/A and valve for one step.

        Parameters
        ----------
        x_c : float
            Command displacement due at the end of the step, m.
        """
        self._command[0] = x_c
        self.loading.drive(0, 0.0, self._command)

    def read(self, n: int) -> None:
        """Sample the sensors at the end of a step (after ``specimen.advance()``).

        Parameters
        ----------
        n : int
            The step (0-based); the noise sample ``n + 1`` is used.
        """
        self.loading.measure(n)

    def run(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Drive the set-up open loop (no numerical substructure) by a command history.

        Parameters
        ----------
        command : ndarray, shape (n,)
            Command displacement per step, m (``n`` ≤ the ``n_steps`` given).

        Returns
        -------
        measured, force : ndarray, shape (n,)
            LVDT and load-cell readings at the end of each step, m and N.
        """
        n = len(command)
        xm = np.empty(n)
        fm = np.empty(n)
        sp, ld = self.specimen, self.loading
        for k in range(n):
            self.command(float(command[k]))
            sp.advance()
            ld.measure(k)
            xm[k] = ld.x_meas[0]
            fm[k] = ld.f_meas[0]
        return xm, fm
