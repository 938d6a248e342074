"""The physical half of vrths-benchmark.

The specimen on its actuator (MJCF), the servo valve and the bare set-up.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from scipy import linalg

from vlab.linearisation import linearise
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.sensors import Sensor, SensorArray, sensors_read
from vlab import mjcf
from vlab.params import ParamSet
from vlab.jit import njit
from vlab.specimen import Specimen, sense_kernel

from .parameters import PARAMS, SPECIMEN_FILE, loop_steps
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
    return pp.a1b0 * p["daq.dac_limit_v"] / (pp.a2 * p["actuator.velocity_limit"] * pp.b2)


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


class BenchmarkServoValve:
    """Second-order servo-valve spool and its flow, stepped once per control step.

    ``ẍ_v + β1 ẋ_v + β2 x_v = β2·u/u_max`` (spool normalised to ±1 at
    ``u = ±u_max``), solved exactly over the step with ``u`` held (zero-order
    hold, matrix exponential computed once). :meth:`rate` returns ``ṡ`` for
    the step: ``v_max·x̄_v`` (times ``√(1 − sign(x̄_v)·P_L/P_s)`` with the
    orifice law) ``− (a3/a2)·F``, ``x̄_v`` the spool's mean over the step.
    The arithmetic is the kernel :func:`benchmark_valve_rate`; :attr:`kernel`
    is what it takes (coefficients and the spool state, in arrays).

    Parameters
    ----------
    pp : PlantParameters
        Uses ``β1``, ``β2``, ``a2``, ``a3``.
    dt : float
        Control step, s.
    u_max : float
        Command giving full spool opening, V (the D/A range).
    v_max : float
        Piston speed at full opening and no load, m/s.
    force_capacity : float
        ``A·P_s``, N (orifice law).
    orifice : bool
        Use the pressure-drop flow law.
    """

    def __init__(self, pp: PlantParameters, dt: float, u_max: float, v_max: float,
                 force_capacity: float, orifice: bool = False):
        a = np.zeros((4, 4))
        a[0, 1] = 1.0
        a[1, 0], a[1, 1], a[1, 3] = -pp.b2, -pp.b1, pp.b2 / u_max
        a[2, 0] = 1.0
        e = linalg.expm(a * dt)
        self.v_max = float(v_max)
        self.leak = float(pp.a3 / pp.a2)
        self.inv_cap = 1.0 / float(force_capacity)
        self.orifice = bool(orifice)
        # [transition p00 p01 p10 p11, input g0 g1, step mean m0 m1 m2, v_max, a3/a2, 1/(A·P_s),
        #  orifice law (1) or linear (0)]
        self._coef = np.array([e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 3], e[1, 3],
                               e[2, 0] / dt, e[2, 1] / dt, e[2, 3] / dt, self.v_max, self.leak,
                               self.inv_cap, 1.0 if self.orifice else 0.0], dtype=float)
        #: spool position (element 0, for the watchdogs) and its rate, 1/s
        self.spool_state = self._state = np.zeros(2)
        #: what :func:`benchmark_valve_rate` takes
        self.kernel = (self._coef, self._state)

    @property
    def x(self) -> float:
        """Spool position, fraction of full opening."""
        return float(self._state[0])

    @x.setter
    def x(self, value: float) -> None:
        self._state[0] = value

    @property
    def xd(self) -> float:
        """Spool velocity, fraction of full opening per s."""
        return float(self._state[1])

    @xd.setter
    def xd(self, value: float) -> None:
        self._state[1] = value

    def reset(self) -> None:
        """Spool centred, at rest."""
        self._state[:] = 0.0

    def rate(self, u: float, force: float) -> float:
        """Advance the spool over one step under ``u`` (V); return ``ṡ`` for the step, m/s.

        Parameters
        ----------
        u : float
            D/A output held over the step, V.
        force : float
            Oil-column force at the start of the step, N.
        """
        return benchmark_valve_rate(self.kernel, float(u), float(force))


@njit
def benchmark_valve_rate(valve, u: float, force: float) -> float:
    """:meth:`BenchmarkServoValve.rate` (a kernel): the spool over one step, then the flow.

    Parameters
    ----------
    valve : tuple
        :attr:`BenchmarkServoValve.kernel`; its spool state is advanced.
    u : float
        D/A output held over the step, V.
    force : float
        Oil-column force at the start of the step, N.

    Returns
    -------
    float
        ``ṡ`` for the step, m/s.
    """
    c, state = valve
    x, xd = state[0], state[1]
    mean = c[6] * x + c[7] * xd + c[8] * u
    state[0] = c[0] * x + c[1] * xd + c[4] * u
    state[1] = c[2] * x + c[3] * xd + c[5] * u
    q = c[9] * mean
    if c[12] != 0.0:
        r = force * c[11]
        drop = 1.0 - (r if mean >= 0.0 else -r)
        q *= math.sqrt(drop) if drop > 0.0 else 0.0
    return q - c[10] * force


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


class ServoHydraulicSetup:
    """The benchmark's actuator with the specimen attached, one control step at a time.

    :meth:`command` runs the servo-controller (``u = K_p(gain·x_c − x_m)``),
    the D/A converter (saturation and quantisation) and the valve, and sets
    the oil-column rate in MuJoCo; after ``specimen.advance()``, :meth:`read`
    samples the LVDT and the load cell.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
        The plant built (nominal or drawn).
    n_steps : int
        Steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
        Sensor noise.
    exact_sensors : bool
        Noise-free, unquantised sensors.
    """

    def __init__(self, p: ParamSet, pp: PlantParameters, n_steps: int,
                 rng: np.random.Generator, exact_sensors: bool = False):
        dt, dtp = loop_steps(p)
        self.dt = dt
        self.plant = pp
        self.spec = _hydraulic_spec(p, pp)
        self.specimen = Specimen(build_physical(p, False, pp), dt, dtp)
        self.m_e, self.c_e, self.k_e = built_specimen(self.specimen.model)
        bits = int(p["daq.bits"])
        stroke, fcap = p["actuator.stroke"], self.spec.force_capacity_n
        sensors = (Sensor("actuator.lvdt", "lvdt", unit="m", noise_rms=p["sensors.lvdt_noise"],
                          resolution=2 * stroke / 2 ** bits),
                   Sensor("actuator.load_cell", "load_cell", unit="N",
                          noise_rms=p["sensors.force_noise"], resolution=2 * fcap / 2 ** bits))
        self.sensors = SensorArray(sensors, self.specimen, n_steps, rng, ideal=exact_sensors)
        self.u_max = float(p["daq.dac_limit_v"])
        self.u_res = 2 * self.u_max / 2 ** bits
        self.kp = servo_gain(p, pp)
        self.gain = pp.gain
        self.valve = BenchmarkServoValve(pp, dt, self.u_max, p["actuator.velocity_limit"], fcap,
                                         orifice=p["hydraulics.flow_law"] == "orifice")
        self.i_act = self.specimen.actuator_index("actuator")
        self._ctrl = self.specimen.ctrl
        self._af = self.specimen.actuator_force
        # the DAQ's last readings and output: [x_meas m, f_meas N, u V]
        self._io = np.zeros(3)
        #: what :func:`setup_command` and :func:`setup_read` take
        self.kernel = (np.array([self.kp, self.gain, self.u_max, self.u_res]), self._io,
                       self.valve.kernel, self._ctrl, self._af, self.i_act,
                       self.specimen.kernel, self.sensors.kernel)

    @property
    def x_meas(self) -> float:
        """Last LVDT reading, m."""
        return float(self._io[0])

    @property
    def f_meas(self) -> float:
        """Last load-cell reading, N."""
        return float(self._io[1])

    @property
    def u(self) -> float:
        """Last D/A output to the servo-valve, V."""
        return float(self._io[2])

    def command(self, x_c: float) -> None:
        """Servo-controller, D/A and valve for one step.

        Parameters
        ----------
        x_c : float
            Command displacement due at the end of the step, m.
        """
        setup_command(self.kernel, float(x_c))

    def read(self, n: int) -> None:
        """Sample the sensors at the end of a step (after ``specimen.advance()``).

        Parameters
        ----------
        n : int
            The step (0-based); the noise sample ``n + 1`` is used.
        """
        self.specimen.sense()
        v = self.sensors.read(n + 1)    # the Python method: a sensor fault replaces it
        io = self._io
        io[0] = v[0]
        io[1] = v[1]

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
        sp = self.specimen
        for k in range(n):
            self.command(float(command[k]))
            sp.advance()
            self.read(k)
            xm[k] = self.x_meas
            fm[k] = self.f_meas
        return xm, fm


@njit
def setup_command(setup, x_c: float) -> None:
    """:meth:`ServoHydraulicSetup.command` (a kernel): servo-controller, D/A, valve, oil-column rate.

    ``u = K_p (gain·x_c − x_m)``, saturated to the D/A range and quantised
    (round half to even, as Python's ``round``); the valve's ``ṡ`` goes to
    MuJoCo's ``ctrl``.

    Parameters
    ----------
    setup : tuple
        :attr:`ServoHydraulicSetup.kernel`.
    x_c : float
        Command displacement due at the end of the step, m.
    """
    par, io, valve, ctrl, af, i, _specimen, _sensors = setup
    u = par[0] * (par[1] * x_c - io[0])
    lim = par[2]
    if u > lim:
        u = lim
    elif u < -lim:
        u = -lim
    q = par[3]
    u = q * (np.rint(u / q) + 0.0)
    io[2] = u
    ctrl[i] = benchmark_valve_rate(valve, u, af[i])


@njit
def setup_read(setup, n: int) -> None:
    """:meth:`ServoHydraulicSetup.read` in compiled steps: ``mj_forward``, then the LVDT and the load cell.

    Parameters
    ----------
    setup : tuple
        :attr:`ServoHydraulicSetup.kernel`.
    n : int
        The step (0-based); the noise sample ``n + 1`` is used.
    """
    _par, io, _valve, _ctrl, _af, _i, specimen, sensors = setup
    sense_kernel(specimen)
    sensors_read(sensors, n + 1)
    values = sensors[6]
    io[0] = values[0]
    io[1] = values[1]
