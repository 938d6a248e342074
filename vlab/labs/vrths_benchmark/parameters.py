"""The vrths-benchmark parameters, reference structure, channels and loop steps."""

from __future__ import annotations

import numpy as np

from vlab import params
from vlab.params import Param, ParamSet

#: Condensed stiffness of the reference structure, N/m (LABS.md).
K_REFERENCE = np.array([[26054883.88, -23133938.88, 5937035.46],
                        [-23133938.88, 32560774.19, -14419970.78],
                        [5937035.46, -14419970.78, 9267275.51]])
#: case → (mass per floor kg, modal damping ratio)
CASES = {1: (1000.0, 0.05), 2: (1100.0, 0.04), 3: (1300.0, 0.03), 4: (1000.0, 0.03)}
#: El Centro 1940 N–S peak ground acceleration, g (the intensity's unit)
EL_CENTRO_PGA_G = 0.34
DEFAULT_INTENSITY = 0.4

PARAMS = (
    Param("case", 1, "-", "benchmark case: 1..4 (floor mass 1000/1100/1300/1000 kg, "
          "modal damping 5/4/3/3 %)", minimum=1, maximum=4),
    Param("specimen.mass", 29.13, "kg", "specimen mass m_e", minimum=1e-3),
    Param("specimen.stiffness", 1190e3, "N/m", "specimen stiffness k_e (nominal)", minimum=1.0),
    Param("specimen.damping_ratio", 0.0097, "-", "specimen damping ratio ζ_e", minimum=0.0,
          maximum=1.0),
    Param("plant.gain", 1.0261, "-", "benchmark plant: reference gain of the servo-controller",
          minimum=1e-3),
    Param("plant.a1b0", 2.1283e13, "N/(s·m)", "benchmark plant: servo-valve gain a1·β0",
          minimum=1.0),
    Param("plant.a2", 4.2297e6, "N/m", "benchmark plant: natural velocity feedback a2 "
          "(oil-column stiffness 4β_eA²/V_t)", minimum=1.0),
    Param("plant.a3", 3.3, "1/s", "benchmark plant: actuator pole a3 (leakage), nominal",
          minimum=0.0),
    Param("plant.b1", 425.0, "1/s", "benchmark plant: servo-valve β1 (nominal)", minimum=0.0),
    Param("plant.b2", 9.9976e4, "1/s²", "benchmark plant: servo-valve β2 (nominal)",
          minimum=1.0),
    Param("uncertainty.mode", "auto", "-", "plant uncertainty: auto (drawn when --seed is "
          "given, nominal otherwise), nominal, sampled", choices=("auto", "nominal", "sampled")),
    Param("uncertainty.a3_std", 1.3, "1/s", "standard deviation of a3", minimum=0.0),
    Param("uncertainty.b1_std", 3.3, "1/s", "standard deviation of β1", minimum=0.0),
    Param("uncertainty.b2_std", 3.3e3, "1/s²", "standard deviation of β2", minimum=0.0),
    Param("uncertainty.ke_std", 50e3, "N/m", "standard deviation of k_e", minimum=0.0),
    *params.loop_params(4096.0, "control step / 4"),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the numerical substructure",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("actuator.model", "servo-hydraulic", "-",
          "servo-hydraulic (the benchmark plant) or pure-delay (an ideal actuator that imposes "
          "the command exactly, actuator.delay_ms late)", choices=("servo-hydraulic", "pure-delay")),
    Param("actuator.delay_ms", 0.0, "ms", "delay of the pure-delay actuator", minimum=0.0,
          maximum=200.0),
    Param("actuator.force_limit", 8900.0, "N", "actuator force capacity A·P_s (interlock)",
          minimum=1.0),
    Param("actuator.stroke", 0.05, "m", "actuator stroke (±, interlock)", minimum=1e-4),
    Param("actuator.velocity_limit", 0.5, "m/s", "piston speed at rated valve flow Q_max/A",
          minimum=1e-3),
    Param("hydraulics.supply_pressure", 20.7e6, "Pa", "supply pressure P_s", minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus β_e (sets V_t)",
          minimum=1e7),
    Param("hydraulics.flow_law", "linear", "-", "valve flow: linear (the benchmark's model) or "
          "orifice (Q ∝ x_v·√(1 − sign(x_v)·P_L/P_s))", choices=("linear", "orifice")),
    Param("daq.dac_limit_v", 3.8, "V", "D/A output range (±): servo-valve command saturation",
          minimum=0.01),
    Param("daq.bits", 18, "bit", "D/A and A/D resolution", minimum=8, maximum=32),
    Param("sensors.lvdt_noise", 1.6e-5, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.force_noise", 2.2, "N", "load-cell noise RMS", minimum=0.0),
    Param("interlock.energy_ratio", 1.0, "-", "instability interlock: stop when the energy the "
          "interface injects exceeds this multiple of the energy the damping dissipates (0: off)",
          minimum=0.0),
    Param("interlock.energy_floor", 0.1, "J", "instability interlock: injected energy below "
          "which it never trips", minimum=0.0),
    Param("interlock.hold_s", 0.5, "s", "instability interlock: how long the energy condition "
          "must hold", minimum=0.0),
    Param("specimen.file", "", "-", "MJCF of the physical half (empty: vlab/assets/"
          "vrths-benchmark.xml); what it says is the specimen"),
)
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "vrths-benchmark.xml"

OUTPUTS = ("floor1.disp", "floor1.abs_acc", "floor2.disp", "floor2.abs_acc", "floor3.disp",
           "floor3.abs_acc")
ACTUATORS = ("actuator",)
N_DOF = 3
DOF = 0


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step, s.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    """
    return params.loop_steps(p, 4)
