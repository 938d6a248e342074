"""berkeley-insulator: RTHS of a 230-kV porcelain insulator post on a shake table (seed 003).

A lab file of the shake-table kind (``lab.toml``: ``kind = "shake-table"``,
``analysis = "vlab.labs.berkeley_insulator:BerkeleyAnalysis"``): the kind runs
the table, its controller, the partition, the DAQ and the compiled loop; this
package holds the seed's own parts (:mod:`.seed_analysis`): the insulator's
design (:mod:`.insulator`), its MJCF and the conventional-test rig
(:mod:`.specimen`), the conventional test and the linear reference
(:mod:`.reference`), the bare-table feed-forward error compensator
(:mod:`.commissioning`, on the table rig of :mod:`.loading`), the report
sections and sweep (:mod:`.analysis`), identify/stability/plan (:mod:`.planning`).

The physical half is one insulator post (the jaw post of a vertical-break
disconnect switch, open blade) bolted through a load cell to the 1.22 m ×
1.22 m UC-Berkeley table: a steel platform on rollers, held down against
overturning, driven by one 111.2 kN, ±127 mm, 889 mm/s actuator. The
computational half is the SDOF support structure under the insulator,
``m ü + c u̇ + k u − f = −m ü_g`` (k = 9.63 kN/mm, m = 2.63 t, ζ = 1 %,
T = 0.104 s), integrated by explicit Newmark (central difference) at 1 ms;
every millisecond the table is commanded to the support top's absolute
displacement ``u_g + u`` and the load cell's force ``f`` (the force the
insulator exerts on the support top, its inertia and damping included) goes
back into the equation (:class:`vlab.hybrid.displacement_partition.DisplacementPartition`).

Insulator model *(choice, LABS.md: tuned to ≈ 5 Hz)*: a 2.29 m post (the
height of a 230-kV station post), 150 kg of porcelain with sheds spread over
its height, a 25 kg jaw-contact fitting at the top and a 20 kg base flange
above the load cell. The porcelain core (⌀ 0.14 m, E = 100 GPa, aluminous
porcelain) is a chain of rigid segments joined by hinges of stiffness
``EI/ℓ`` (ℓ the segment length); the cemented base flange is a rotational
spring whose stiffness is solved so that the first fixed-base frequency of
the MuJoCo model is ``insulator.frequency_hz`` (5.13 Hz, the frequency the seed
identified in RTHS). The porcelain alone would be about 15 Hz: the base
connection is what makes a post this flexible. Damping: a dashpot at the
flange solved for ``insulator.damping_ratio`` in the first mode, the segment
hinges stiffness-proportional (the same ratio at the rod's own bending
frequency, capped at half-critical damping of the highest chain mode). Strain gauges on the two faces of the base (±x): ``ε = ±M·c/(E·I)``
with ``M`` the bending moment at the base (a MuJoCo torque sensor at the
flange hinge) and ``c`` the core radius. Failure strain 800 µε *(choice)*:
the strain at the base under the 8.9 kN (2000 lbf) rated cantilever load at
the top, as a pull-over test would find it.

Table hardware *(choice, within the seed's figures)*: 700 kg platform,
rollers with 2 kN·s/m viscous and 1 kN Coulomb friction, piston area
``111.2 kN / 21 MPa``, rated flow ``0.889 m/s × area``, 2.5 l oil column
(≈ 42 Hz with the insulator), 1.6 ms servo-valve. Two table controllers:

* ``table.control=pid`` — PID on the LVDT with differential-pressure
  stabilisation (:class:`vlab.loading.servo.TableServo`), the seed's set-up;
  its delay is compensated by the feed-forward error compensator identified
  on the bare table (``--compensator feedforward-error``, the default);
* ``table.control=tvc`` — three-variable control
  (:class:`vlab.loading.tvc.ThreeVariableController`): velocity and
  acceleration feed-forward from the command, acceleration feedback instead
  of ΔP feedback to damp the oil column.

What the virtual lab shows: the ΔP feedback of the displacement controller
makes the table compliant to the insulator's base shear, so the table lags at
the insulator's frequency (control–structure interaction), and the
feed-forward error compensator, a velocity lead, overshoots the table's
acceleration at short periods (seed 003, Fig. 8). The support-top
acceleration and the peak base strain still match the conventional test
within a few per cent, the insulator's histories to ≈ 20 % RMS; with TVC to
≈ 4 %.

The reference is a *virtual conventional shake-table test*
(:func:`conventional_test`): the same MuJoCo insulator on a physical MuJoCo
support (slide joint with the support's m, k, c) on an ideal table driven by
the same ground motion (``reference.*``). ``reference_target.*`` is the exact
response of the linearised whole model (:func:`linear_reference`).

Motion: the seed used a Landers-based record matched to the IEEE 693 RRS. The
default here is ``synthetic:ieee693`` (High level, 2 %) matched from 1 Hz
(``f_min=1``), scaled to the 0.5 g ZPA: matched from 0.3 Hz its ground
displacement is 0.23–1 m, far beyond the ±127 mm stroke, while from 1 Hz it is
≈ 0.06 m (≈ 0.045 m after the table's 0.2 Hz high-pass) and every frequency
that matters here (support 1.9–10 Hz, insulator 5 Hz) is still matched.
"""

from __future__ import annotations

from .parameters import (ACTUATORS, FLANGE_THICKNESS, F_SUPPORT, G, HOLDDOWN_ARM, OUTPUTS,
                         OUTPUT_MEANINGS, PARAMS, PLATFORM_HALF, RIG_FILE, SENSORS, SPECIMEN_FILE,
                         SPECIMEN_FILES, SUPPORT_HEIGHT, actuator_specs, loop_steps, _NO_SENSORS)
from .insulator import (InsulatorDesign, design_insulator, insulator_design, _INSULATOR_KEYS,
                        _add_insulator, _base_spec, _chain_matrices, _design_cached,
                        _fixed_base_spec, _freqs)
from .specimen import (build_conventional, build_physical, design_conventional, design_physical,
                       sensors, support_structure, _check_physics_step, _cst_sensors)
from .reference import (LinearModel, conventional_test, coupled_frequencies, linear_reference,
                        linearised_conventional, rk4_physics_step, _linear_cached, _linearise,
                        _loop_acc)
from .loading import (TableRig, bare_table_simulate, table_servo_settings, tvc_settings,
                      _BARE_CACHE, _BARE_KEYS)
from .commissioning import TableFeedforwardError, table_plant_model, _table_identification
from .planning import identify, insulator_impedance, plan_demands, stability
from .analysis import (SWEEP_PGA_G, SWEEP_SUMMARY, extra_report, free_vibration, identify_sdof,
                       sweep_defaults, sweep_metrics, sweep_plot, table_spectra)
from .seed_analysis import BerkeleyAnalysis, seed_params  # noqa: F401 (the lab file's analysis)


def preset():
    """The berkeley-insulator :class:`~vlab.labs.Preset`: its lab file (``lab.toml``, the shake-table kind)."""
    from vlab.labfile import load_lab_file
    from vlab.labs import shipped_lab_file
    return load_lab_file(shipped_lab_file("berkeley-insulator"))
