"""jhu-4story: substructure shake-table test with a force-controlled actuator (seed 001).

The whole structure is a 4-storey linear shear building (every storey 70 kg,
5·10⁴ N/m, 187 N·s/m: first mode 1.48 Hz, 1.75 %). Storey 1 is physical, on a
small uniaxial shake table; storeys 2–4 are computed. A hydraulic actuator on a
reaction frame pushes on floor 1 through a load cell with the restoring force
of the first computational storey; the computed storeys are driven at their
base by the accelerometer on floor 1.

The preset is a lab file of the shake-table kind, ``lab.toml``
(``partition.type = "force"``; the MJCF ``vlab/assets/jhu-4story.xml``: a
150 kg platform on a 25 kN table actuator (±0.1 m), a 5 kN force actuator
(±0.1 m) whose 3 kg ram reaches the floor through a 5·10⁷ N/m load cell — a
documented *(choice)* after "realistic values compatible with the Johns
Hopkins shake table", LABS.md). The force loop is the seed's: a force
controller C_f shaped on the identified plant plus the decoupling controller
C_D, designed at commissioning (``[[channel]] controller = "loop-shaping"``,
:mod:`vlab.labs.shake_table.loop_shaping`); the table runs three-variable
control tuned on the same commissioning's table FRF.

This package is only the seed's own analysis (:mod:`.analysis`,
:class:`JhuAnalysis`: its report, ``identify``, ``stability``, ``plan`` and the
interaction step test of the seed's Fig. 3).
"""

from __future__ import annotations

from .analysis import (InteractionStep, JhuAnalysis, force_loop_run, identify,
                       interaction_step_test, interface_impedance, plan_demands, stability)

__all__ = ["JhuAnalysis", "InteractionStep", "interaction_step_test", "identify", "stability",
           "plan_demands", "interface_impedance", "force_loop_run", "preset", "shipped_lab"]


def preset():
    """The jhu-4story :class:`~vlab.labs.Preset`: its lab file (``lab.toml``)."""
    from vlab.labfile import load_lab_file
    from vlab.labs import shipped_lab_file
    return load_lab_file(shipped_lab_file("jhu-4story"))


def shipped_lab():
    """The preset's :class:`~vlab.labs.shake_table.ShakeTableLab` (its ``lab.toml``)."""
    from vlab.labs import get_preset
    return get_preset("jhu-4story").kind
