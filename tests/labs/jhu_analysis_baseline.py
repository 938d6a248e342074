"""jhu-4story's seed analysis as the preset's own code computed it, before the move onto the kind.

``data/jhu_analysis_before.json`` was written on top of the commit it names (committed in 1f38cd5), by
this module's then ``main()``, from the preset's own code (``vlab.labs.jhu_4story``'s
``interaction_step_test``, ``planning.jhu_identify``, ``jhu_stability`` and
``planning.plan_demands``, since deleted) on the pinned CPU paths with no disk cache:
the interaction step test (seed 001, Fig. 3, PID and TVC, with and without C_D),
``identify``'s force loop, ``stability`` and ``plan``'s demands on a fixed motion.
:func:`on_the_kind` computes the same with :mod:`vlab.labs.jhu_4story.analysis` on
the preset's lab file (``test_jhu_4story_shake_table.py`` compares).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np


FIXTURE = Path(__file__).parent / "data" / "jhu_analysis_before.json"
#: plan's motion: a fixed 3-s record at the loop rate, m/s²
PLAN_DT = 1e-3


def plan_motion() -> np.ndarray:
    """The fixed motion the plan demands are compared on."""
    t = PLAN_DT * np.arange(3001)
    return 2.0 * np.sin(2 * np.pi * 1.5 * t) * np.exp(-0.3 * t)


def summary(step, ident, stab, demands) -> dict:
    """The compared figures of the four results."""
    out = {"interaction": {k: [float(s.peak_measured_n), float(s.peak_physical_n),
                               float(np.sum(np.abs(s.physical_n)))] for k, s in step.items()},
           "identify": {"delay_s": ident["delay_s"], "equivalent_delay_s": ident["equivalent_delay_s"],
                        "fit_error_pct": ident["fit_error_pct"],
                        "H_abs_sum": float(np.sum(np.abs(ident["frf"].H))),
                        "H_angle_sum": float(np.sum(np.angle(ident["frf"].H)))},
           "stability": {k: v for k, v in stab.items()},
           "plan": [[d.name, d.unit, float(d.capacity), float(np.max(np.abs(d.history))),
                     float(np.sum(d.history))] for d in demands]}
    return json.loads(json.dumps(out))


def _no_disk_cache() -> None:
    # the commissioning's design is identified with quantised sensors, so it is CPU-path
    # dependent (1e-10 relative): computed here, in the pinned child, not read from a cache
    # another process may have filled
    os.environ["VLAB_CACHE"] = "off"


def on_the_kind(lab_file: str = "jhu-4story") -> dict:
    """The same figures from :mod:`vlab.labs.jhu_4story.analysis` on a lab file of the kind."""
    _no_disk_cache()
    from vlab.labs import get_preset
    from vlab.labs.jhu_4story import analysis
    from vlab.params import ParamSet
    lab = get_preset(lab_file).kind
    p = ParamSet(lab.PARAMS)
    step = {f"{control}-{'cd' if dec else 'no-cd'}": analysis.interaction_step_test(
        lab, p, decoupling=dec, step_m=0.005, control=control)
        for control in ("pid", "tvc") for dec in (False, True)}
    demands, _ = analysis.plan_demands(lab, p, plan_motion(), PLAN_DT)
    return summary(step, analysis.identify(lab, p), analysis.stability(lab, p), demands(1.0))
