"""The ub-3story parameters, channels, named outputs and loop steps."""

from __future__ import annotations

from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.tvc_tuning import control_params
from vlab import params
from vlab.params import Param, ParamSet

G = 9.80665

PARAMS = (
    Param("alpha_m", 0.0, "-", "mass splitting: virtual share of the experimental mass, its "
          "inertia applied by the actuator", minimum=0.0, maximum=0.95),
    Param("alpha_l", 0.5, "-", "load splitting: share of the base-acceleration load applied by "
          "the table (the rest by the actuator)", minimum=0.0, maximum=1.0),
    Param("alpha_p", 0.5, "-", "load splitting: share of the top force applied by the table as an "
          "equivalent base acceleration (the rest by the actuator)", minimum=0.0, maximum=1.0),
    Param("specimen.mass_fraction", 0.0, "-", "share of the floor mass physically built; "
          "0: 1 − alpha_m, as the formulation assumes", minimum=0.0, maximum=1.0),
    Param("structure.storey_mass", 50.0, "kg", "mass of every floor", minimum=0.1),
    Param("structure.storey_stiffness", 5.0e4, "N/m", "stiffness of every storey", minimum=1.0),
    Param("structure.storey_damping", 350.0, "N·s/m", "storey dashpot of every storey",
          minimum=0.0),
    Param("structure.top_storeys", 1, "-", "storeys of the top computational substructure "
          "(1: the 3-storey model)", minimum=1, maximum=40),
    Param("structure.top_model", "full", "-", "model of the top substructure integrated in the "
          "loop", choices=("full", "guyan", "modal")),
    Param("structure.top_reduced_dofs", 2, "-", "retained DOFs of a guyan (master floors) or "
          "modal (modes) top model", minimum=1, maximum=40),
    Param("unified.force_extrapolation", 2, "-", "order of the extrapolation of the measured "
          "shear and drift to the end of the step", minimum=0, maximum=2),
    Param("unified.history_window", 6, "-", "samples of the least-squares fit that "
          "extrapolates the measured shear and drift (order + 1: Lagrange)", minimum=1, maximum=16),
    Param("unified.virtual_inertia", "equilibrium", "-", "estimate of the floor acceleration of "
          "the virtual mass", choices=("equilibrium", "measured")),
    Param("unified.top_coupling", "displacement", "-", "the top substructure is driven by the "
          "experimental floor's displacement and velocity (the seed's) or by its acceleration",
          choices=("displacement", "acceleration")),
    *params.loop_params(1000.0, "control step / 5"),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the computed substructures",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("table.platform_mass", 100.0, "kg", "shake-table platform and ram mass", minimum=1.0),
    Param("table.kp", 1500.0, "V/m", "table servo-controller proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "table servo-controller integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "table servo-controller derivative gain", minimum=0.0),
    Param("table.dp_gain", 9.0e-5, "V/N", "differential-pressure feedback gain", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass on the differential-pressure feedback",
          minimum=0.0),
    Param("table.velocity_feedforward", 1.0, "-", "total fraction of the reference velocity "
          "fed forward to the table valve, the P term's one-step lead kp·g_v·Δt included "
          "(1: no lag)", minimum=0.0, maximum=1.5),
    Param("table.valve_lead", True, "-", "feed the reference acceleration forward too (times "
          "the spool time constant): a flat displacement response"),
    Param("table.highpass_hz", 0.25, "Hz", "high-pass of the record (zero phase, offline): the "
          "test's ground motion and the table's displacement", minimum=0.01, maximum=2.0),
    Param("table.stroke", 0.15, "m", "table actuator stroke (±)", minimum=1e-3),
    Param("table.piston_area", 1.2e-3, "m²", "table actuator piston area", minimum=1e-6),
    Param("table.rated_flow", 1.0e-3, "m³/s", "table servo-valve rated flow", minimum=1e-7),
    *control_params("pid", kd=610.0, ka=0.014, velocity_feedforward=0.97, lead_s=0.0016),
    Param("loading.model", "servo-hydraulic", "-", "servo-hydraulic (the table and the actuator "
          "as built) or pure-delay (both impose their targets exactly, loading.delay_ms late)",
          choices=("servo-hydraulic", "pure-delay")),
    Param("loading.delay_ms", 0.0, "ms", "delay of the pure-delay loading system", minimum=0.0,
          maximum=1000.0),
    Param("loading.table_extra_delay_ms", 0.0, "ms", "the pure-delay table's delay beyond "
          "loading.delay_ms (a table and an actuator of different delays)", minimum=0.0,
          maximum=1000.0),
    Param("loading.actuator_extra_delay_ms", 0.0, "ms", "the pure-delay actuator's delay beyond "
          "loading.delay_ms", minimum=0.0, maximum=1000.0),
    Param("actuator.control", "series-spring", "-", "inner loop of the actuator",
          choices=("effective-force", "force", "series-spring")),
    Param("actuator.piston_area", 1.5e-4, "m²", "actuator piston area", minimum=1e-6),
    Param("actuator.oil_volume", 5.0e-5, "m³", "actuator chamber volume", minimum=1e-7),
    Param("actuator.rated_flow", 1.5e-4, "m³/s", "actuator servo-valve rated flow", minimum=1e-7),
    Param("actuator.stroke", 0.15, "m", "actuator stroke (±)", minimum=1e-3),
    Param("actuator.ram_mass", 2.0, "kg", "actuator ram mass", minimum=0.01),
    Param("actuator.load_cell_stiffness", 5.0e7, "N/m", "load cell stiffness (force and "
          "effective-force control)", minimum=1e3),
    Param("actuator.series_stiffness", 2.0e4, "N/m", "series spring (series-spring control)",
          minimum=1e2),
    Param("actuator.force_bandwidth_hz", 30.0, "Hz", "force loop corner ω_f/2π", minimum=0.5),
    Param("actuator.velocity_compensation", 1.0, "-", "share of the natural velocity feedback "
          "cancelled by effective-force control", minimum=0.0, maximum=1.5),
    Param("actuator.valve_lead", True, "-", "compensate the spool lag with the measured "
          "acceleration (velocity compensation, or the piston loop's feed-forward)"),
    Param("actuator.displacement_bandwidth_hz", 15.0, "Hz", "piston loop bandwidth "
          "(series-spring control)", minimum=0.5),
    Param("actuator.velocity_feedforward", 1.0, "-", "total velocity feed-forward of the piston "
          "loop, the P term's one-step lead included (series-spring control)", minimum=0.0,
          maximum=1.5),
    Param("actuator.dp_gain", 0.0, "V/N", "differential-pressure feedback of the piston loop "
          "(series-spring control; too slow at 1 kHz for the ram's oil-column mode)",
          minimum=0.0),
    Param("actuator.dp_highpass_hz", 30.0, "Hz", "high-pass on the actuator's differential-"
          "pressure feedback", minimum=0.1),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure of both actuators",
          minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("cross.mode", "lead", "-", "cross-compensation: lead both channels, or delay the faster",
          choices=("lead", "align")),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 0.5, "N", "load-cell and shear noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.velocity_noise", 1.0e-4, "m/s", "velocity transducer noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
    Param("specimen.file", "", "-", "MJCF of the physical half (empty: vlab/assets/ub-3story.xml); "
          "what it says is the specimen"),
)
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "ub-3story.xml"

ACTUATORS = ("table", "actuator")
N_BASE = 1
#: broadband excitation of the seed's frequency-response comparison
FRF_MOTION = "synthetic:white-noise?duration=120&f_low=0.3&f_high=20&rms_g=0.03&seed=7"


def n_floors(p: ParamSet) -> int:
    """Floors of the whole structure: base, experimental, top."""
    return N_BASE + 1 + int(p["structure.top_storeys"])


def outputs_for(p: ParamSet) -> tuple[str, ...]:
    """Named outputs: displacement and absolute acceleration of every floor."""
    out = []
    for i in range(1, n_floors(p) + 1):
        out += [f"floor{i}.disp", f"floor{i}.abs_acc"]
    return tuple(out)


OUTPUTS = outputs_for(ParamSet(PARAMS))


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step (automatic: five substeps), s."""
    return params.loop_steps(p, 5)


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec, HydraulicActuatorSpec]:
    """Table and actuator hydraulics."""
    return (HydraulicActuatorSpec.from_params(p, "table", 2e-12, oil_volume_m3=3e-4),
            HydraulicActuatorSpec.from_params(p, "actuator", 1e-12))
