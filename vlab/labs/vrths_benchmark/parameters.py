"""vrths-benchmark's own parameters, its four cases and the reference frame's stiffness.

Everything else the preset runs with is a key of the displacement kind
(:mod:`vlab.labs.displacement.schema`) given in ``lab.toml``.
"""

from __future__ import annotations

import numpy as np

from vlab.params import Param

#: Condensed stiffness of the reference structure, N/m (LABS.md).
K_REFERENCE = np.array([[26054883.88, -23133938.88, 5937035.46],
                        [-23133938.88, 32560774.19, -14419970.78],
                        [5937035.46, -14419970.78, 9267275.51]])
#: case → (mass per floor kg, modal damping ratio)
CASES = {1: (1000.0, 0.05), 2: (1100.0, 0.04), 3: (1300.0, 0.03), 4: (1000.0, 0.03)}
#: El Centro 1940 N–S peak ground acceleration, g (the intensity's unit)
EL_CENTRO_PGA_G = 0.34
DEFAULT_INTENSITY = 0.4
#: the benchmark's nominal specimen (LABS.md): mass kg, stiffness N/m, damping ratio — what the
#: partition subtracts from the frame (the MJCF is the specimen built)
NOMINAL_SPECIMEN = (29.13, 1190e3, 0.0097)

#: the analysis's ``--set`` parameters, after the displacement kind's
ANALYSIS_PARAMS = (
    Param("case", 1, "-", "benchmark case: 1..4 (floor mass 1000/1100/1300/1000 kg, "
          "modal damping 5/4/3/3 %)", minimum=1, maximum=4),
    Param("uncertainty.mode", "auto", "-", "plant uncertainty: auto (drawn when --seed is "
          "given, nominal otherwise), nominal, sampled", choices=("auto", "nominal", "sampled")),
    Param("uncertainty.a3_std", 1.3, "1/s", "standard deviation of the servo's a3", minimum=0.0),
    Param("uncertainty.b1_std", 3.3, "1/s", "standard deviation of the servo's β1", minimum=0.0),
    Param("uncertainty.b2_std", 3.3e3, "1/s²", "standard deviation of the servo's β2",
          minimum=0.0),
    Param("uncertainty.ke_std", 50e3, "N/m", "standard deviation of the specimen's stiffness k_e",
          minimum=0.0),
)

OUTPUTS = ("floor1.disp", "floor1.abs_acc", "floor2.disp", "floor2.abs_acc", "floor3.disp",
           "floor3.abs_acc")
ACTUATORS = ("actuator",)
N_DOF = 3
DOF = 0


def shipped_lab():
    """The preset's :class:`~vlab.labs.displacement.DisplacementLab` (its ``lab.toml``)."""
    from vlab.labs import get_preset
    return get_preset("vrths-benchmark").kind


def loop_steps(p, lab=None) -> tuple[float, float]:
    """Control step and physics step, s.

    Parameters
    ----------
    p : ParamSet
    lab : DisplacementLab, optional
        Default: the preset's.
    """
    return (lab or shipped_lab()).loop_steps(p)
