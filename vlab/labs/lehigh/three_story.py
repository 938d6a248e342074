"""lehigh-3story: the Lehigh DBF with one MR damper in the 3-storey prototype (seed 002, Case I).

A thin module binding :class:`vlab.labs.lehigh.lab.LehighLab` to Case I for the
preset registry; the lab itself is documented in :mod:`vlab.labs.lehigh`.
"""

from __future__ import annotations

import sys

from .lab import LEHIGH_3STORY as _LAB

PARAMS = _LAB.PARAMS
ACTUATORS = _LAB.ACTUATORS
OUTPUTS = _LAB.OUTPUTS
LAB = _LAB
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "lehigh-3story.xml"
loop_steps = _LAB.loop_steps
build_physical = _LAB.build_physical
actuator_specs = _LAB.actuator_specs
assemble = _LAB.assemble
outputs = _LAB.outputs
extra_report = _LAB.extra_report
plant_model = _LAB.plant_model


def preset():
    """The lehigh-3story :class:`~vlab.labs.Preset`."""
    return _LAB.preset(sys.modules[__name__])
