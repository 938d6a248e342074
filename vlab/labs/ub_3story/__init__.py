"""ub-3story: unified force-based real-time dynamic hybrid simulation (seed 000).

The whole structure is a 3-storey linear shear building (LABS.md, ub-3story);
the middle storey is built on a small shake table with a hydraulic actuator
at its top, the base storey and the top storey are computed
(:mod:`vlab.hybrid.unified`). Mass splitting ``alpha_m`` and load splitting
``alpha_l``, ``alpha_p`` decide who applies what: the five cases of the seed's
proof-of-concept are ``--set alpha_m=… --set alpha_l=… --set alpha_p=…`` with
(0.77, 0, 0), (0, 0.5, 0.5), (0, 1, 1), (0, 0, 0), (0, 1, 0).

Storey and hardware parameters are a documented *(choice)* at pilot scale:

* every storey 50 kg, 5·10⁴ N/m, 350 N·s/m (modes 2.24, 6.28, 9.07 Hz with
  4.9, 13.8, 19.9 % damping: all three inside the seed's 1–10 Hz plot; the
  seed's peak amplitude ≈ 8 suggests a model at least this damped — with
  ζ₁ ≈ 2 % every 0.1 ms of loading-system timing error costs several % of
  response);
* a 100 kg platform on a 25 kN table actuator (1.2·10⁻³ m², 21 MPa, ±0.15 m,
  oil column 2.7·10⁷ N/m) in displacement control: P on the LVDT, velocity
  and spool-lag (``τ_v ẍ``) feed-forward of the reference, ΔP stabilisation
  (``table.control = pid``, the default), or three-variable control tuned at
  commissioning on the table identified with the storey on (``tvc``; it halves
  the unfiltered acceleration error but not the error over the motion's band,
  so PID stays the default);
* a 3.15 kN actuator (1.5·10⁻⁴ m², ±0.15 m, oil column 2.5·10⁶ N/m) on a
  reaction frame, its 2 kg ram pushing on the specimen's floor through a
  2·10⁴ N/m series spring (dynamic force control, the default) or a
  5·10⁷ N/m load cell (force and effective-force control);
* the reduced-mass specimen carries ``specimen.mass_fraction`` of the floor
  mass (default ``1 − alpha_m``: 11.5 kg in case 1); the storey's columns
  are instrumented for shear (the restoring force the base needs).

The test's ground motion is the record high-passed at ``table.highpass_hz``
(the part a table of finite stroke can reproduce, :func:`test_motion`); the
base substructure, the table's displacement reference and the reference
simulation all use it, ``reference_target`` keeps the raw record.

Computational side: base storey and top substructure (``structure.top_storeys``
storeys; ``structure.top_model`` = full, guyan or modal with
``structure.top_reduced_dofs`` retained DOFs) integrated explicitly at the
loop rate, the top driven by the experimental floor's displacement and
velocity (``unified.top_coupling``). Compensation (seed 000):
``actuator.control`` = ``series-spring`` (displacement control through a
series spring with displacement feedback), ``effective-force`` (force loop
with natural-velocity-feedback compensation) or ``force`` (the same loop
without it); ``--compensator`` = ``none`` (default), ``smith`` (Smith
predictor), ``cross`` (cross-compensation of the table's and the actuator's
delays, ``cross.mode``) or any of the library's, given the loop models and
the delays identified on the virtual set-up before the test
(:func:`identify_channels`).
"""

from __future__ import annotations

from vlab.controllers.cross_compensation import CrossCompensation
from vlab.labs.kind import LabKind
from vlab.params import ParamSet

from .parameters import (ACTUATORS, FRF_MOTION, G, N_BASE, OUTPUTS, PARAMS, SPECIMEN_FILE,
                         actuator_specs, loop_steps, n_floors, outputs_for)
from .specimen import (build_physical, built_mass, coupling_stiffness, design_physical,
                       experimental_storey, sensors)
from .loading import (IdealTableActuatorLoading, PureDelayLoading, TableActuatorLoading, TableFeedforward,
                      inner_controller, table_closed_loop_tf, table_feedforward,
                      table_servo_settings, velocity_feedback_test)
from .commissioning import (IDENTIFICATION_S, UnifiedSmith, actuator_plant, channel_delays,
                            identify_channels, model_delays, _identification_run, _identified)
from .structure import assemble, outputs, split, test_motion, three_way, top_model, whole_structure
from .analysis import (acceleration_frf, extra_report, frequency_response_figures,
                       plot_frequency_responses, seed_comparison, whole_structure_frf, _FIG_KEYS,
                       _peak)
from .planning import PLAN_ASSUMPTIONS, identify, plan_demands, specimen_load, stability
from vlab.table_fidelity import following_support


class Ub3StoryKind(LabKind):
    """ub-3story's code as a :class:`~vlab.labs.kind.LabKind`."""

    specimen_files = {"specimen.file": SPECIMEN_FILE}
    feedback_sensors = {"table": "table.lvdt", "actuator": "actuator.load_cell"}
    not_servable_because = ("its partition is unified force-based (the site imposes "
                            "displacements on a specimen on a fixed reaction)")
    loop_steps = staticmethod(loop_steps)
    build_physical = staticmethod(build_physical)
    actuator_specs = staticmethod(actuator_specs)
    assemble = staticmethod(assemble)
    add_outputs = staticmethod(outputs)
    output_names = staticmethod(outputs_for)
    extra_report = staticmethod(extra_report)
    plan_demands = staticmethod(plan_demands)
    plan_assumptions = PLAN_ASSUMPTIONS
    identify = staticmethod(identify)
    stability = staticmethod(stability)

    @staticmethod
    def table_acceleration(p, record, ground_acc, dt):
        """The table accelerometer against the acceleration the unified partition asked of it."""
        return following_support(record["table.measured"], record["table.target"], dt)


def preset():
    """The ub-3story :class:`~vlab.labs.Preset`."""
    from vlab.labs import Preset, compensators_with
    return Preset(
        id="ub-3story",
        title="middle storey of a 3-storey model on a shake table with an actuator; unified "
              "force-based partition with mass and load splitting",
        partition="unified",
        source="seed 000: Shao & Reinhorn, unified force-based real-time dynamic hybrid "
               "simulation (UB)",
        params=PARAMS,
        actuators=ACTUATORS,
        sensors=tuple(s.name for s in sensors(ParamSet(PARAMS), False)),
        outputs=OUTPUTS,
        compensators=compensators_with(CrossCompensation, UnifiedSmith),
        default_compensator="none",
        default_motion="synthetic:clough-penzien?duration=20&seed=1",
        default_pga_g=0.1,
        kind=Ub3StoryKind(),
    )
