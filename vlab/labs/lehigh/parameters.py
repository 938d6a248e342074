"""The Lehigh DBF's data (seed 002, in N, m, kg), its two cases and their parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlab.devices.damper_control import DAMPER_LAWS
from vlab import params
from vlab.params import Param

KN = 1.0e3
G = 9.80665

#: the frame's condensed 3×3 stiffness (see the module notes), N/m
K_FRAME = np.array([[6.10e4, -3.90e4, 9.4e3],
                    [-3.90e4, 5.55e4, -2.00e4],
                    [9.4e3, -2.00e4, 1.12e4]]) * KN
CASE1_MASS = np.array([98.1, 98.1, 70.8]) * 1e3
CASE1_K = np.array([[8.0e4, -5.6e4, 9.4e3], [-5.6e4, 8.2e4, -3.1e4], [9.4e3, -3.1e4, 1.9e4]]) * KN
CASE1_C = np.array([[225.0, -100.0, 3.8], [-100.0, 176.0, -81.0], [3.8, -81.0, 83.5]]) * KN
CASE2_MASS = np.array([109, 107, 107, 110, 110, 110, 110, 110, 118], float) * 1e3
CASE2_UPPER_K = np.array([3.9e4, 3.8e4, 3.1e4, 2.5e4, 2.0e4, 1.9e4]) * KN
CASE2_DBF_SHARE = 0.92
CASE2_DAMPING = 0.025
N_DBF_FLOORS = 3
ACTUATORS = ("act1", "act2", "act3")
EL_CENTRO_STANDIN = "synthetic:clough-penzien?duration=30&omega_g=15.6&zeta_g=0.6&seed=1940"


@dataclass(frozen=True)
class Case:
    """One of the two structures the DBF stands in.

    Attributes
    ----------
    id : str
        Preset id.
    title : str
        One line.
    n_floors : int
        Floors of the whole structure.
    damper_floors : tuple of int
        Storeys (1-based) with an MR damper on their bracing.
    intensity : float
        Default motion intensity factor.
    time_scale : float
        Default similitude time scale of the motion.
    q_coc, q_odcoc : float
        LQR weights on the absolute accelerations, (m/s²)⁻² (forces in kN).
    """

    id: str
    title: str
    n_floors: int
    damper_floors: tuple
    intensity: float
    time_scale: float
    q_coc: float
    q_odcoc: float


CASE_3STORY = Case("lehigh-3story", "3-storey damped braced frame with an MR damper on floor 1 "
                   "(3 actuators) in the 3-storey prototype (Case I)", 3, (1,), 0.5,
                   math.sqrt(0.6), 1.0e5, 1.0e5)
CASE_9STORY = Case("lehigh-9story", "3-storey damped braced frame with MR dampers on floors 1 "
                   "and 2 (3 actuators) in the 9-storey benchmark (Case II)", 9, (1, 2), 0.15,
                   1.0, 7.0e4, 5.0e4)


def _params(case: Case) -> tuple:
    model = (Param("structure.model", "seed-matrices", "-", "analytical 9-storey benchmark: the "
                   "seed's printed K and C (vlab.labs.lehigh.benchmark9), the same with K11 read "
                   "as 8.7e4 kN/m (a lost digit), or vlab's earlier shear idealisation",
                   choices=("seed-matrices", "seed-matrices-k11", "shear-idealisation")),) \
        if case.n_floors == 9 else ()
    return model + (
        Param("structure.mass_factor", 1.0, "-", "factor on the analytical floor masses (robustness "
              "study; the damper controller keeps its nominal design)", minimum=0.2, maximum=5.0),
        Param("structure.storey_height", 8.38 / 3, "m", "storey height for drift ratios", minimum=0.1),
        Param("motion.intensity", case.intensity, "-", "factor on the default motion's ground "
              "acceleration (seed: 50 % 3-storey, 15 % 9-storey); not applied to --motion or with "
              "--pga (the PGA the test applies) unless set here", minimum=0.0, maximum=10.0),
        Param("motion.time_scale", case.time_scale, "-", "similitude time scale of the default "
              "motion (√0.6 for the 60 % specimen in the 3-storey case); --motion and "
              "--time-scale replace it unless set here", minimum=0.1, maximum=10.0),
        *params.loop_params(1024.0, "control step / 8"),
        Param("substructure.integrator", "rk4", "-", "integrator of the computational substructure",
              choices=("rk4", "exact", "exact-linear", "cr", "central-difference", "kr-alpha")),
        Param("damper.control", "overdriven-clipped-optimal", "-", "MR damper command law",
              choices=DAMPER_LAWS),
        Param("damper.v_max", 2.5, "V", "maximum operational command (passive-on)", minimum=0.0,
              maximum=7.5),
        Param("damper.v_overdrive", 7.5, "V", "overdriving command of ODCOC", minimum=0.0, maximum=7.5),
        Param("damper.v_backdrive", -7.5, "V", "backdriving command of ODCOC", minimum=-7.5,
              maximum=0.0),
        Param("damper.q_coc", case.q_coc, "(m/s²)⁻²", "LQR weight on absolute accelerations, COC "
              "(forces in kN, R = I)", minimum=1e-6),
        Param("damper.q_odcoc", case.q_odcoc, "(m/s²)⁻²", "LQR weight on absolute accelerations, "
              "ODCOC", minimum=1e-6),
        Param("damper.design_model", "identified", "-", "structure model of the damper regulator: "
              "the identified DBF or the nominal one", choices=("identified", "nominal")),
        Param("damper.design_ground_rms", 1.0, "m/s²", "RMS of the 20-Hz band-limited white-noise "
              "ground motion assumed by the regulator's Kalman filter", minimum=1e-6),
        Param("damper.acc_filter_hz", 20.0, "Hz", "low-pass (2nd-order Butterworth) on the "
              "accelerations fed to the damper regulator (0: none)", minimum=0.0),
        Param("damper.design_sensor_noise", 0.3, "m/s²", "acceleration noise assumed by the Kalman "
              "filter", minimum=1e-6),
        Param("damper.driver_time_constant_s", 0.010, "s", "PWM current driver time constant",
              minimum=1e-4, maximum=1.0),
        Param("damper.coil_resistance_ohm", 5.0, "Ω", "coil resistance R", minimum=0.01),
        Param("damper.coil_inductance_h", 0.10, "H", "constant coil inductance L0", minimum=1e-4),
        Param("damper.coil_saturable_inductance_h", 0.15, "H", "coil inductance lost to saturation",
              minimum=0.0),
        Param("damper.coil_saturation_current_a", 2.5, "A", "current at which half of it is lost",
              minimum=0.01),
        Param("dbf.floor_mass", 3150.0, "kg", "mass of each DBF floor", minimum=1.0),
        Param("dbf.brace_mass", 300.0, "kg", "mass of each bracing DOF", minimum=1.0),
        Param("dbf.brace1_stiffness", 48600.0e3, "N/m", "bracing stiffness, floor 1", minimum=1e3),
        Param("dbf.brace2_stiffness", 42135.0e3, "N/m", "bracing stiffness, floor 2", minimum=1e3),
        Param("dbf.damping_ratio", 0.05, "-", "modal damping ratio of the DBF", minimum=0.0,
              maximum=0.5),
        Param("actuator.model", "servo-hydraulic", "-", "servo-hydraulic (the three actuators as "
              "built, under the chosen compensation) or pure-delay (every actuator imposes its "
              "command exactly, actuator.delay_ms late; the load cells read the specimen's force)",
              choices=("servo-hydraulic", "pure-delay")),
        Param("actuator.delay_ms", 0.0, "ms", "delay of the pure-delay actuators", minimum=0.0,
              maximum=1000.0),
        Param("actuator.piston_area", 0.111, "m²", "piston area of each actuator", minimum=1e-4),
        Param("actuator.oil_volume", 0.13, "m³", "chamber volume of each actuator", minimum=1e-4),
        Param("actuator.rated_flow", 0.0667, "m³/s", "servo-valve rated flow", minimum=1e-5),
        Param("actuator.stroke", 0.25, "m", "actuator stroke (±)", minimum=0.01),
        Param("actuator.valve_time_constant", 0.004, "s", "servo-valve time constant", minimum=1e-4),
        Param("limits.drift", 0.023, "m", "interstorey drift limit of the DBF frame (seed: 1 % of "
              "the storey height, 23 mm); an interlock stops the test beyond it", minimum=1e-4),
        Param("hydraulics.supply_pressure", 20.7e6, "Pa", "supply pressure", minimum=1e5),
        Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil",
              minimum=1e7),
        Param("servo.kp", 1200.0, "V/m", "inner servo-loop proportional gain", minimum=1.0),
        Param("servo.dp_gain", 1.0e-6, "V/N", "differential-pressure stabilisation gain", minimum=0.0),
        Param("servo.dp_highpass_hz", 1.0, "Hz", "high-pass of the differential-pressure feedback",
              minimum=0.0),
        Param("tracking.ff_order", 3, "-", "poles per channel of the identified servo-hydraulic model",
              minimum=1, maximum=5),
        Param("tracking.fit_hz", 25.0, "Hz", "upper end of the identification fit band", minimum=1.0),
        Param("tracking.feedback", True, "-", "LQG feedback of the model-based actuator control"),
        Param("tracking.q_error", 3.0, "-", "LQR weight on the output deviation (relative to the "
              "command weight)", minimum=0.0),
        Param("tracking.q_integral", 3.0e3, "1/s²", "LQR weight on the integral of the tracking "
              "error", minimum=0.0),
        Param("identification.duration_s", 24.0, "s", "length of the MIMO servo-hydraulic "
              "identification test", minimum=4.0),
        Param("identification.rms_m", 0.001, "m", "RMS of each actuator's band-limited "
              "identification command", minimum=1e-5),
        Param("identification.damper_state", "auto", "-", "damper during the servo identification: "
              "on (v_max), off (0 V) or auto (off for passive-off, on otherwise)",
              choices=("auto", "on", "off")),
        Param("sensors.lvdt_noise", 2.0e-5, "m", "LVDT noise RMS", minimum=0.0),
        Param("sensors.force_noise", 200.0, "N", "actuator load-cell noise RMS", minimum=0.0),
        Param("sensors.damper_force_noise", 100.0, "N", "damper load-cell noise RMS", minimum=0.0),
        Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range", minimum=8,
              maximum=32),
        Param("reference.substeps", 4, "-", "substeps per loop step of the reference simulation",
              minimum=1, maximum=64),
    )
