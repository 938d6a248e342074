"""Every preset's report equals the one recorded before the specimens became MJCF files.

The fixture ``data/reports_before_assets.json`` was written by
``reports_baseline.py`` from the commit it names (the labs' MjSpec builders);
the same cases now run on ``vlab/assets/``. Tracking, accuracy, peaks, limits
and the lab-specific entries (criteria, design figures) must agree to 1e-9
relative (a float rounded in the report compares exactly).

The ideal cases compare with that fixture on any machine. The realistic ones
quantise their sensors, which makes them differ between CPUs (see
``reports_baseline.py``); they run on pinned CPU paths in one child process and
compare with ``data/reports_pinned_cpu.json``. That was recorded at d5a90c7 and
equals, to the bit on the pinned paths, f95edd6, whose realistic cases matched
the first fixture in CI on the machines that recorded it.
"""

from __future__ import annotations

import json
import math

import pytest

import reports_baseline as rb

FIXTURE = json.loads(rb.FIXTURE.read_text())
PINNED = json.loads(rb.PINNED_FIXTURE.read_text())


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


def _compare_case(key: str, recorded: dict, got: dict) -> None:
    want = {k: v for k, v in recorded.items() if k not in rb.IGNORED}  # echoes since ignored
    errors: list = []
    _compare(key, want, json.loads(json.dumps(got)), errors)  # as report.json holds it
    assert not errors, "\n".join(errors[:20])


IDEAL = [lab for lab, ideal in rb.CASES if ideal]
REALISTIC = [lab for lab, ideal in rb.CASES if not ideal]


@pytest.mark.slow
@pytest.mark.parametrize("lab", IDEAL, ids=[rb.case_key(lab, True) for lab in IDEAL])
def test_ideal_report_unchanged(lab):
    key = rb.case_key(lab, True)
    _compare_case(key, FIXTURE["cases"][key], rb.run_case(lab, True))


@pytest.fixture(scope="module")
def pinned_reports():
    return rb.run_pinned(REALISTIC)


@pytest.mark.slow
@pytest.mark.parametrize("lab", REALISTIC)
def test_realistic_report_unchanged(lab, pinned_reports):
    key = rb.case_key(lab, False)
    _compare_case(key, PINNED["cases"][key], pinned_reports[key])


def test_pinned_fixture_covers_every_realistic_case():
    assert set(PINNED["cases"]) == {rb.case_key(lab, False) for lab in REALISTIC}
