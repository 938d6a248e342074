"""The recorded preset reports that the specimen-as-data rebuild must reproduce.

``python tests/labs/reports_baseline.py`` wrote
``tests/labs/data/reports_before_assets.json`` from the code *before* the
specimens moved to ``vlab/assets/`` (commit recorded in the file); the test
``test_reports_unchanged.py`` reruns the same cases and compares.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

#: (preset, ideal) cases: default command, fixed seed, a short duration
DURATION_S = 3.0
SEED = 7
CASES = [(lab, ideal) for lab in ("jhu-4story", "vrths-benchmark", "berkeley-insulator",
                                  "ub-3story", "lehigh-3story", "lehigh-9story")
         for ideal in (False, True)]
#: report entries that must not change (timing and wall-clock entries excluded)
COMPARED = ("status", "abort_reason", "tracking", "accuracy", "accuracy_vs_target_motion",
            "peaks", "limits")
IGNORED = ("timing", "parameters", "lab", "seed", "ideal", "compensator", "motion", "recording",
           "faults", "applied_motion")
FIXTURE = Path(__file__).parent / "data" / "reports_before_assets.json"
#: parameters that select the model the fixture was recorded with: lehigh-9story's analytical
#: building became the seed's printed matrices later (issue 19); the fixture checks the
#: specimen move on the model it was recorded with
RECORDED_WITH = {"lehigh-9story": {"structure.model": "shear-idealisation"},
                 # the lab's own time factor of its default motion is since applied to the
                 # record before resampling (issue 16); given explicitly, the lab applies it on
                 # the loop grid as it did when the fixture was recorded
                 "lehigh-3story": {"motion.time_scale": math.sqrt(0.6)}}


def case_key(lab: str, ideal: bool) -> str:
    """The fixture's key of one case."""
    return f"{lab}{' --ideal' if ideal else ''}"


def run_case(lab: str, ideal: bool) -> dict:
    """The report entries compared for one case (everything but timing and echoes)."""
    from vlab.rehearsal import rehearse
    report = rehearse(lab, duration=DURATION_S, seed=SEED, ideal=ideal,
                      overrides=RECORDED_WITH.get(lab)).report
    return {k: v for k, v in report.items() if k not in IGNORED}


def main() -> None:
    """Record every case into the fixture."""
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            check=True).stdout.strip()
    out = {"commit": commit, "duration_s": DURATION_S, "seed": SEED, "cases": {}}
    for lab, ideal in CASES:
        out["cases"][case_key(lab, ideal)] = run_case(lab, ideal)
        print(case_key(lab, ideal), "done", flush=True)
    FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
