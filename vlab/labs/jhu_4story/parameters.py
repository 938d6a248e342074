"""The jhu-4story parameters, channels and loop steps."""

from __future__ import annotations

from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.tvc_tuning import control_params
from vlab import params
from vlab.params import Param, ParamSet

G = 9.80665

PARAMS = (
    Param("structure.storey_mass", 70.0, "kg", "mass of every floor", minimum=1e-3),
    Param("structure.storey_stiffness", 5.0e4, "N/m", "stiffness of every storey", minimum=1.0),
    Param("structure.storey_damping", 187.0, "N·s/m", "storey dashpot of every storey", minimum=0.0),
    *params.loop_params(1000.0, "automatic — control step / 5, or one RK4 step per control "
                        "step for the ideal loading system"),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the computed storeys",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("table.platform_mass", 150.0, "kg", "shake-table platform and ram mass", minimum=1.0),
    Param("table.kp", 1500.0, "V/m", "table servo-controller proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "table servo-controller integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "table servo-controller derivative gain", minimum=0.0),
    Param("table.dp_gain", 9.0e-5, "V/N", "differential-pressure (oil-column force) feedback "
          "that damps the oil-column resonance", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass on the differential-pressure feedback",
          minimum=0.0),
    Param("table.velocity_feedforward", 0.0, "-",
          "fraction of the reference velocity fed forward to the table valve (0: PID only)",
          minimum=0.0, maximum=1.5),
    *control_params("tvc", kd=600.0, ka=0.025, velocity_feedforward=0.93, lead_s=0.0017),
    Param("table.highpass_hz", 0.5, "Hz", "high-pass of the acceleration-to-displacement "
          "conversion of the table reference", minimum=0.01, maximum=2.0),
    Param("table.stroke", 0.1, "m", "table actuator stroke (±)", minimum=1e-3),
    Param("table.piston_area", 1.2e-3, "m²", "table actuator piston area", minimum=1e-6),
    Param("table.rated_flow", 1.0e-3, "m³/s", "table servo-valve rated flow", minimum=1e-7),
    Param("force.piston_area", 2.5e-4, "m²", "force actuator piston area", minimum=1e-6),
    Param("force.oil_volume", 5.0e-5, "m³", "force actuator chamber volume", minimum=1e-7),
    Param("force.rated_flow", 2.5e-4, "m³/s", "force actuator servo-valve rated flow", minimum=1e-7),
    Param("force.stroke", 0.1, "m", "force actuator stroke (±)", minimum=1e-3),
    Param("force.ram_mass", 3.0, "kg", "force actuator ram mass", minimum=0.01),
    Param("force.load_cell_stiffness", 5.0e7, "N/m", "load cell stiffness", minimum=1e4),
    Param("force.crossover_hz", 30.0, "Hz", "wanted gain crossover of the force loop "
          "(lowered if the margins require it)", minimum=0.5),
    Param("force.gain_margin_db", 8.0, "dB", "required gain margin of the force loop", minimum=1.0),
    Param("force.phase_margin_deg", 50.0, "deg", "required phase margin of the force loop",
          minimum=10.0, maximum=89.0),
    Param("force.decoupling", True, "-", "use the decoupling controller C_D"),
    Param("force.model", "servo-hydraulic", "-",
          "loading model: servo-hydraulic (the table and force actuator as built) or pure-delay "
          "(an ideal table, the force applied exactly force.delay_ms late)",
          choices=("servo-hydraulic", "pure-delay")),
    Param("force.delay_ms", 0.0, "ms", "delay of the pure-delay force actuator", minimum=0.0,
          maximum=1000.0),
    Param("force.compensator_model", "linearised", "-",
          "closed force loop the force channel's compensator is built on: the rig's "
          "linearisation (planning.force_loop_frf, within 0.1 ms of the loop as run at the "
          "structure's first mode) or the loop-shaping design's prediction on the identified "
          "plant (about 1 ms too slow there; vlab before issue 27's force-loop fix)",
          choices=("linearised", "design")),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure of both actuators",
          minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 0.5, "N", "load-cell noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
    Param("specimen.file", "", "-", "MJCF of the physical half (empty: vlab/assets/"
          "jhu-4story.xml); what it says is the specimen"),
)
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "jhu-4story.xml"

OUTPUTS = ("floor1.disp", "floor1.abs_acc", "floor2.disp", "floor2.abs_acc", "floor3.disp",
           "floor3.abs_acc", "floor4.disp", "floor4.abs_acc")
ACTUATORS = ("table", "force")
N_STOREYS = 4


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step (automatic: five substeps), s."""
    return params.loop_steps(p, 5)


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec, HydraulicActuatorSpec]:
    """Table and force actuators."""
    return (HydraulicActuatorSpec.from_params(p, "table", 2e-12, oil_volume_m3=3e-4),
            HydraulicActuatorSpec.from_params(p, "force", 1e-12))
