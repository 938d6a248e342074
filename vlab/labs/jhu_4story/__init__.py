"""jhu-4story: substructure shake-table test with a force-controlled actuator (seed 001).

The whole structure is a 4-storey linear shear building (every storey 70 kg,
5·10⁴ N/m, 187 N·s/m: first mode 1.48 Hz, 1.75 %). Storey 1 is physical, on a
small uniaxial shake table; storeys 2–4 are computed. A hydraulic actuator on a
reaction frame pushes on floor 1 through a load cell with the restoring force
of the first computational storey; the computed storeys are driven at their
base by the accelerometer on floor 1.

Hardware is a documented *(choice)* after "realistic values compatible with
the Johns Hopkins shake table" (LABS.md): a 150 kg platform on a 25 kN table
actuator (±0.1 m), and a 5 kN force actuator (±0.1 m) whose ram (3 kg) reaches
the floor through a 5·10⁷ N/m load cell. The oil column of each actuator is
the stiffness ``4β_eA²/V_t`` in MuJoCo; valves are stepped in Python
(:mod:`vlab.loading.hydraulics`). The table runs three-variable control tuned
at commissioning on its identified FRF (``table.control = tvc``, the default;
``pid``: the PID servo with Δp feedback of the seed's set-up).
"""

from __future__ import annotations

from .parameters import (ACTUATORS, G, N_STOREYS, OUTPUTS, PARAMS, SPECIMEN_FILE, actuator_specs,
                         loop_steps)
from .specimen import (build_physical, design_physical, physical_storey, sensors,
                       table_force_range, table_servo_settings)
from .commissioning import (IDENTIFICATION_EXPERIMENTS, IDENTIFICATION_PERIODS,
                            IDENTIFICATION_PERIOD_S, IDENTIFICATION_TABLE_KP, design,
                            force_plant_model, table_plant_model, _design_cached,
                            _identification_experiment, _identify_and_design)
from .loading import (IdealTableForceLoading, InteractionStep, TableForceLoading,
                      interaction_step_test)
from .structure import assemble, outputs, whole_structure
from .planning import (PLAN_ASSUMPTIONS, jhu_identify, jhu_interface_impedance, jhu_stability,
                       plan_demands)

from vlab.labs.kind import LabKind
from vlab.table_fidelity import following_motion


class Jhu4StoryKind(LabKind):
    """jhu-4story's code as a :class:`~vlab.labs.kind.LabKind`."""

    specimen_files = {"specimen.file": SPECIMEN_FILE}
    feedback_sensors = {"table": "table.lvdt", "force": "force.load_cell"}
    not_servable_because = ("its partition is force-based (the site imposes displacements on a "
                            "specimen on a fixed reaction)")
    loop_steps = staticmethod(loop_steps)
    build_physical = staticmethod(build_physical)
    actuator_specs = staticmethod(actuator_specs)
    assemble = staticmethod(assemble)
    add_outputs = staticmethod(outputs)
    plan_assumptions = PLAN_ASSUMPTIONS
    identify = staticmethod(jhu_identify)
    stability = staticmethod(jhu_stability)
    plan_demands = staticmethod(plan_demands)

    @staticmethod
    def table_acceleration(p, record, ground_acc, dt):
        """The table accelerometer against its displacement reference's acceleration."""
        return following_motion(record["table.measured"], ground_acc, dt, float(p["table.highpass_hz"]))


def preset():
    """The jhu-4story :class:`~vlab.labs.Preset`."""
    from vlab.controllers.force_control import PseudoInverseFeedforward
    from vlab.labs import Preset, compensators_with
    return Preset(
        id="jhu-4story",
        title="first storey of a 4-storey shear building on a shake table, force-controlled "
              "actuator at its top",
        partition="force",
        source="seed 001: Stehman & Nakata, 10NCEE 2014",
        params=PARAMS,
        actuators=ACTUATORS,
        sensors=("floor1.acc", "floor1.lvdt", "table.lvdt", "table.acc", "force.load_cell"),
        outputs=OUTPUTS,
        compensators=compensators_with(PseudoInverseFeedforward),
        default_compensator="pseudo-inverse",
        default_motion="synthetic:clough-penzien?duration=20&seed=1",
        default_pga_g=0.2,
        kind=Jhu4StoryKind(),
        compensated_channels=("force", "table"),
    )
