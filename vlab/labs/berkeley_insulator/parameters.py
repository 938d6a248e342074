"""The berkeley-insulator parameters, specimen files, channels, named outputs and loop steps."""

from __future__ import annotations

import math

import mujoco

from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab import params
from vlab.loading.tvc_tuning import control_params
from vlab.params import Param, ParamSet

G = 9.80665
#: default support frequency: k = 9.63 kN/mm with m = 2.63 t (T = 0.104 s)
F_SUPPORT = math.sqrt(9.63e6 / 2630.0) / (2 * math.pi)

PARAMS = (
    Param("support.mass", 2630.0, "kg", "mass of the SDOF support structure (computed)", minimum=1.0),
    Param("support.frequency_hz", round(F_SUPPORT, 4), "Hz",
          "support frequency; k = m(2πf)² (default: k = 9.63 kN/mm, T = 0.104 s)",
          minimum=0.1, maximum=50.0),
    Param("support.damping_ratio", 0.01, "-", "support damping ratio (c = 2ζ√(km))",
          minimum=0.0, maximum=0.5),
    *params.loop_params(1000.0, "control step / 5 on the table, the longest stable RK4 step "
                        "for the ideal table and the conventional test"),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the support (seed: explicit Newmark)",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("insulator.height", 2.29, "m", "height of the porcelain post", minimum=0.2, maximum=10.0),
    Param("insulator.mass", 150.0, "kg", "porcelain mass (sheds included), spread over the height",
          minimum=1.0),
    Param("insulator.top_mass", 25.0, "kg", "jaw-contact fitting at the top", minimum=0.0),
    Param("insulator.flange_mass", 20.0, "kg", "base flange above the load cell", minimum=0.1),
    Param("insulator.segments", 5, "-", "rigid segments of the porcelain chain", minimum=2,
          maximum=20),
    Param("insulator.core_diameter", 0.14, "m", "diameter of the porcelain core at the gauges",
          minimum=0.01),
    Param("insulator.youngs_modulus", 1.0e11, "Pa", "Young's modulus of the porcelain",
          minimum=1e8),
    Param("insulator.frequency_hz", 5.13, "Hz", "first fixed-base frequency (sets the flange "
          "stiffness; seed: 5.13 Hz in RTHS)", minimum=0.5, maximum=50.0),
    Param("insulator.damping_ratio", 0.02, "-", "first-mode damping ratio of the post",
          minimum=0.0, maximum=0.3),
    Param("insulator.failure_strain", 8.0e-4, "-", "failure strain of the porcelain at the base "
          "(pull-over test)", minimum=1e-6),
    Param("table.model", "servo-hydraulic", "-", "servo-hydraulic (the table as built) or "
          "pure-delay (an ideal table, table.delay_ms late)",
          choices=("servo-hydraulic", "pure-delay")),
    Param("table.delay_ms", 0.0, "ms", "delay of the pure-delay table", minimum=0.0,
          maximum=1000.0),
    Param("table.platform_mass", 700.0, "kg", "platform mass (1.22 m × 1.22 m steel)", minimum=1.0),
    Param("table.roller_damping", 2000.0, "N·s/m", "viscous friction of the rollers", minimum=0.0),
    Param("table.friction", 1000.0, "N", "Coulomb friction of rollers and actuator seals",
          minimum=0.0),
    Param("table.force_capacity", 111.2e3, "N", "actuator force capacity (area × supply pressure)",
          minimum=1.0),
    Param("table.stroke", 0.127, "m", "actuator stroke (±)", minimum=1e-3),
    Param("table.velocity_capacity", 0.889, "m/s", "actuator velocity at rated valve flow",
          minimum=1e-3),
    Param("table.oil_volume", 2.5e-3, "m³", "actuator chamber volume including hoses", minimum=1e-6),
    Param("table.highpass_hz", 0.2, "Hz", "high-pass of the ground part of the table's "
          "displacement target", minimum=0.01, maximum=2.0),
    Param("table.kp", 1000.0, "V/m", "displacement control: proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "displacement control: integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "displacement control: derivative gain", minimum=0.0),
    Param("table.velocity_feedforward", 0.0, "-", "displacement control: fraction of the "
          "reference velocity fed forward (0: PID only)", minimum=0.0, maximum=1.5),
    Param("table.dp_gain", 6.0e-5, "V/N", "displacement control: differential-pressure "
          "feedback (damps the oil column)", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass of the differential-pressure feedback "
          "(both controllers)", minimum=0.0),
    # TVC's manual gains by default: the rollers' Coulomb friction makes the table's small-signal
    # FRF (commissioning's) unrepresentative of the test, and auto tuning on it does worse
    # (table_control.py)
    *control_params("pid", kd=1000.0, kv=10.0, ka=0.12, velocity_feedforward=1.0, lead_s=0.0011,
                    tuning="manual"),
    Param("table.tvc_dp_gain", 0.0, "V/N", "manual TVC differential-pressure feedback (0: the "
          "acceleration feedback damps the oil column)", minimum=0.0),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure", minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.0016, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 5.0, "N", "load-cell noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 5.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.strain_noise", 1.0e-6, "-", "strain-gauge noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
    Param("specimen.file", "", "-", "MJCF of the table with the insulator (empty: vlab/assets/"
          "berkeley-insulator.xml); what it says is the specimen"),
    Param("specimen.rig_file", "", "-", "MJCF of the conventional-test rig (empty: vlab/assets/"
          "berkeley-insulator-cst.xml)"),
)
#: the shipped specimen files (vlab/assets/): the table with the insulator, the conventional rig
SPECIMEN_FILE = "berkeley-insulator.xml"
RIG_FILE = "berkeley-insulator-cst.xml"
SPECIMEN_FILES = {"specimen.file": SPECIMEN_FILE, "specimen.rig_file": RIG_FILE}

ACTUATORS = ("table",)
OUTPUTS = ("support.disp", "support.abs_acc", "insulator.top_abs_acc", "insulator.base_strain",
           "insulator.base_force")
#: what each named output is (``vlab describe``)
OUTPUT_MEANINGS = {
    "support.disp": "support-top displacement relative to the ground, m (RTHS: computed)",
    "support.abs_acc": "support-top absolute acceleration, m/s² (RTHS: computed ü + ü_g)",
    "insulator.top_abs_acc": "accelerometer at the insulator top, m/s² (RTHS: measured)",
    "insulator.base_strain": "strain gauge on the −x face of the base (tension +), - "
                             "(RTHS: measured; the +x gauge reads the opposite)",
    "insulator.base_force": "horizontal force of the insulator on the support top, N "
                            "(RTHS: load cell, inertia and damping included)",
}
SENSORS = ("table.lvdt", "table.acc", "table.dp_force", "insulator.load_cell",
           "insulator.top_acc", "insulator.strain_a", "insulator.strain_b")

_NO_SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)   # skip sensors on physics substeps
FLANGE_THICKNESS = 0.03
PLATFORM_HALF = (0.61, 0.61, 0.075)
SUPPORT_HEIGHT = 2.4
HOLDDOWN_ARM = 1.0          # m between the two hold-down beams' lines of action


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step of the realistic set-up, s.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    (dt_control, dt_physics) : tuple of float
    """
    return params.loop_steps(p, 5)


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec]:
    """The table actuator (one channel, ``table``).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    tuple of HydraulicActuatorSpec
        Area ``force capacity / supply pressure``, rated flow ``velocity
        capacity × area``.
    """
    area = p["table.force_capacity"] / p["hydraulics.supply_pressure"]
    return (HydraulicActuatorSpec(
        piston_area_m2=area, oil_volume_m3=p["table.oil_volume"],
        bulk_modulus_pa=p["hydraulics.bulk_modulus"],
        supply_pressure_pa=p["hydraulics.supply_pressure"],
        rated_flow_m3_s=p["table.velocity_capacity"] * area,
        valve_time_constant_s=p["hydraulics.valve_time_constant"],
        leakage_m3_s_pa=2e-12, stroke_m=p["table.stroke"]),)
