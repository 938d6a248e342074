"""lehigh-9story: the Lehigh DBF with two MR dampers in the 9-storey benchmark (seed 002, Case II).

A thin module binding :class:`vlab.labs.lehigh.lab.LehighLab` to Case II for the
preset registry; the lab itself is documented in :mod:`vlab.labs.lehigh`.
"""

from __future__ import annotations

import sys

from .lab import LEHIGH_9STORY as _LAB

PARAMS = _LAB.PARAMS
ACTUATORS = _LAB.ACTUATORS
OUTPUTS = _LAB.OUTPUTS
LAB = _LAB
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "lehigh-9story.xml"
loop_steps = _LAB.loop_steps
build_physical = _LAB.build_physical
actuator_specs = _LAB.actuator_specs
assemble = _LAB.assemble
outputs = _LAB.outputs
extra_report = _LAB.extra_report
plant_model = _LAB.plant_model


def preset():
    """The lehigh-9story :class:`~vlab.labs.Preset`."""
    return _LAB.preset(sys.modules[__name__])
