"""Every preset's report equals the one recorded before the specimens became MJCF files.

The fixture ``data/reports_before_assets.json`` was written by
``reports_baseline.py`` from the commit it names (the labs' MjSpec builders);
the same cases now run on ``vlab/assets/``. Tracking, accuracy, peaks, limits
and the lab-specific entries (criteria, design figures) must agree to 1e-9
relative (a float rounded in the report compares exactly).
"""

from __future__ import annotations

import json
import math

import pytest

import reports_baseline as rb

FIXTURE = json.loads(rb.FIXTURE.read_text())


def _compare(path: str, want, got, errors: list) -> None:
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(want) != set(got):
            errors.append(f"{path}: keys {sorted(want) if isinstance(want, dict) else want} "
                          f"!= {sorted(got) if isinstance(got, dict) else got}")
            return
        for k in want:
            _compare(f"{path}.{k}", want[k], got[k], errors)
    elif isinstance(want, list):
        if not isinstance(got, list) or len(want) != len(got):
            errors.append(f"{path}: {want} != {got}")
            return
        for i, (a, b) in enumerate(zip(want, got)):
            _compare(f"{path}[{i}]", a, b, errors)
    elif isinstance(want, float) and not isinstance(want, bool):
        if not (isinstance(got, (int, float)) and
                (math.isclose(want, got, rel_tol=1e-9, abs_tol=1e-300) or
                 (math.isnan(want) and math.isnan(got)))):
            errors.append(f"{path}: {want!r} != {got!r}")
    elif want != got:
        errors.append(f"{path}: {want!r} != {got!r}")


def test_fixture_covers_every_preset():
    from vlab.labs import PRESET_IDS
    assert {rb.case_key(lab, ideal) for lab, ideal in rb.CASES} == set(FIXTURE["cases"])
    assert {lab for lab, _ in rb.CASES} == set(PRESET_IDS)


@pytest.mark.slow
@pytest.mark.parametrize("lab,ideal", rb.CASES, ids=[rb.case_key(*c) for c in rb.CASES])
def test_report_unchanged(lab, ideal):
    want = {k: v for k, v in FIXTURE["cases"][rb.case_key(lab, ideal)].items()
            if k not in rb.IGNORED}               # entries since ignored (echoes of the input)
    got = json.loads(json.dumps(rb.run_case(lab, ideal)))  # as report.json holds it
    errors: list = []
    _compare(rb.case_key(lab, ideal), want, got, errors)
    assert not errors, "\n".join(errors[:20])
