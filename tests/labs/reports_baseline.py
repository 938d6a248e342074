"""The recorded preset reports that the specimen-as-data rebuild must reproduce.

``python tests/labs/reports_baseline.py`` wrote
``tests/labs/data/reports_before_assets.json`` from the code *before* the
specimens moved to ``vlab/assets/`` (commit recorded in the file); the test
``test_reports_unchanged.py`` reruns the same cases and compares.

The realistic cases quantise their sensors, so they differ between CPUs
(``tests/pinned_cpu.py``): they are recorded and compared on pinned CPU paths,
in a process of their own; ``python tests/labs/reports_baseline.py --pinned``
wrote ``tests/labs/data/reports_pinned_cpu.json``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[2]))  # run as a script: the tests package
from tests.pinned_cpu import PINNED_CPU, call_pinned, git_commit  # noqa: E402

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
           "faults", "applied_motion",
           "table_fidelity")        # added after the fixture (drive iteration); its own tests
FIXTURE = Path(__file__).parent / "data" / "reports_before_assets.json"
#: the realistic cases, recorded on the pinned CPU paths
PINNED_FIXTURE = Path(__file__).parent / "data" / "reports_pinned_cpu.json"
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


def realistic_case_with(lab: str, overrides: dict) -> dict:
    """One realistic case's report entries with more parameters set (for a pinned child)."""
    from vlab.rehearsal import rehearse
    report = rehearse(lab, duration=DURATION_S, seed=SEED, ideal=False,
                      overrides={**(RECORDED_WITH.get(lab) or {}), **overrides}).report
    return {k: v for k, v in report.items() if k not in IGNORED}


def realistic_cases(labs: list[str]) -> dict:
    """``{case key: report entries}`` of the realistic cases of ``labs``."""
    return {case_key(lab, False): run_case(lab, False) for lab in labs}


def run_pinned(labs: list[str]) -> dict:
    """:func:`realistic_cases` in one child process on the pinned CPU paths."""
    return call_pinned(Path(__file__).parent, "reports_baseline", "realistic_cases", labs)


def main(argv: list[str]) -> None:
    """Record every case into the fixture; ``--pinned``: the realistic ones on pinned paths."""
    out = {"commit": git_commit(), "duration_s": DURATION_S, "seed": SEED}
    if argv[:1] == ["--pinned"]:
        out["pinned_cpu"] = PINNED_CPU
        out["cases"] = run_pinned(sorted({lab for lab, _ in CASES}))
        PINNED_FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
        return
    out["cases"] = {}
    for lab, ideal in CASES:
        out["cases"][case_key(lab, ideal)] = run_case(lab, ideal)
        print(case_key(lab, ideal), "done", flush=True)
    FIXTURE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
