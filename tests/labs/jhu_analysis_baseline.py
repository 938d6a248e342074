"""jhu-4story's seed analysis as the preset's own code computed it, for the move onto the kind.

``python tests/labs/jhu_analysis_baseline.py`` wrote ``data/jhu_analysis_before.json``
from the preset's code (``vlab.labs.jhu_4story`` before it became a lab file of the
shake-table kind, commit recorded in the file): the interaction step test (seed 001,
Fig. 3, PID and TVC, with and without C_D), ``identify``'s force loop, ``stability``
and ``plan``'s demands on a fixed motion. ``test_jhu_4story_shake_table.py`` computes
the same with :mod:`vlab.labs.jhu_4story.analysis` on the lab file and compares.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2]))  # run as a script: the tests package
from tests.pinned_cpu import PINNED_CPU, call_pinned, git_commit  # noqa: E402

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


def before() -> dict:
    """The figures from the preset's own code (run on the pinned CPU paths: :func:`main`)."""
    _no_disk_cache()
    from vlab.labs import jhu_4story as jhu
    from vlab.labs.jhu_4story.planning import jhu_identify, plan_demands
    from vlab.params import ParamSet
    p = ParamSet(jhu.PARAMS)
    step = {f"{control}-{'cd' if dec else 'no-cd'}": jhu.interaction_step_test(
        p, decoupling=dec, step_m=0.005, control=control)
        for control in ("pid", "tvc") for dec in (False, True)}
    demands, _ = plan_demands(p, plan_motion(), PLAN_DT)
    return summary(step, jhu_identify(p), jhu.jhu_stability(p), demands(1.0))


def on_the_kind(lab_file: str) -> dict:
    """The same figures from :mod:`vlab.labs.jhu_4story.analysis` on a lab file of the kind."""
    _no_disk_cache()
    from vlab.labfile import load_lab_file
    from vlab.labs.jhu_4story import analysis
    from vlab.params import ParamSet
    lab = load_lab_file(lab_file).kind
    p = ParamSet(lab.PARAMS)
    step = {f"{control}-{'cd' if dec else 'no-cd'}": analysis.interaction_step_test(
        lab, p, decoupling=dec, step_m=0.005, control=control)
        for control in ("pid", "tvc") for dec in (False, True)}
    demands, _ = analysis.plan_demands(lab, p, plan_motion(), PLAN_DT)
    return summary(step, analysis.identify(lab, p), analysis.stability(lab, p), demands(1.0))


def main() -> None:
    """Record :func:`before` on the pinned CPU paths (the sensors quantise: CPU-dependent)."""
    out = {"commit": git_commit(), "pinned_cpu": PINNED_CPU,
           **call_pinned(Path(__file__).parent, "jhu_analysis_baseline", "before")}
    FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
