"""vlab.sweep: grids, validation, parallel runs, results.csv and the plot."""

import csv
import json

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.sweep import expand_grid, flatten_report, format_sweep, parse_grid, run_sweep

PNG = b"\x89PNG\r\n\x1a\n"


def test_parse_grid():
    g = parse_grid(["support.damping_ratio=0.01,0.03, 0.05", "support.frequency_hz=2,5"])
    assert g == {"support.damping_ratio": ["0.01", "0.03", "0.05"],
                 "support.frequency_hz": ["2", "5"]}
    for bad in (["support.damping_ratio"], ["=1,2"], ["a="], ["a=1", "a=2"]):
        with pytest.raises(InputError):
            parse_grid(bad)


def test_expand_grid_first_key_slowest():
    cases = expand_grid({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(cases) == 6
    assert cases[0] == {"a": 1, "b": "x"} and cases[2] == {"a": 1, "b": "z"}
    assert cases[3] == {"a": 2, "b": "x"}


@pytest.mark.parametrize("grid, overrides, match", [
    ({"support.no_such_key": [1]}, {}, "unknown parameter"),
    ({"support.damping_ratio": ["abc"]}, {}, "expected a number"),
    ({"support.damping_ratio": [0.9]}, {}, "allowed range"),
    ({"support.damping_ratio": [0.01]}, {"support.damping_ratio": 0.02}, "both in the grid"),
    ({}, {}, "grid is empty"),
])
def test_bad_grids_are_rejected_before_running(grid, overrides, match):
    with pytest.raises(InputError, match=match):
        run_sweep("berkeley-insulator", grid, overrides=overrides, workers=1, duration=0.5)


def test_bad_lab_and_compensator():
    with pytest.raises(InputError, match="unknown lab"):
        run_sweep("no-such-lab", {"a": [1]})
    with pytest.raises(InputError):
        run_sweep("berkeley-insulator", {"support.damping_ratio": [0.01]}, compensator="nope",
                  duration=0.5)


def test_flatten_report():
    rep = {"status": "completed", "abort_reason": None,
           "accuracy": {"x.disp": {"rms_error_pct": 1.0, "peak_error_pct": 2.0}},
           "peaks": {"hybrid.x.disp": 0.1},
           "tracking": {"table": {"delay_ms": 0.5, "rms_error_pct": 3.0, "peak_error_pct": 4.0}},
           "limits": {"table": {"stroke": [0.05, 0.127]}},
           "timing": {"real_time_factor": 20.0, "wall_s": 1.0}}
    row = flatten_report(rep)
    assert row["accuracy.x.disp.rms_error_pct"] == 1.0
    assert row["peaks.hybrid.x.disp"] == 0.1
    assert row["tracking.table.delay_ms"] == 0.5
    assert row["limits.table.stroke"] == 0.05
    assert row["status"] == "completed" and row["abort_reason"] == ""


def test_parallel_sweep_writes_results_and_plot(tmp_path):
    seen = []
    grid = {"support.damping_ratio": ["0.01", "0.05"], "support.frequency_hz": [4.0, 6.0]}
    rows = run_sweep("berkeley-insulator", grid, workers=2, out_dir=tmp_path, duration=2.0,
                     ideal=True, seed=1, progress=seen.append)
    assert len(rows) == 4
    assert [(r["support.damping_ratio"], r["support.frequency_hz"]) for r in rows] == \
        [(0.01, 4.0), (0.01, 6.0), (0.05, 4.0), (0.05, 6.0)]       # grid order, parsed values
    assert all(r["status"] == "completed" for r in rows)
    done = [p.done for p in seen]
    assert done == sorted(done) and done[-1] == 4 and seen[-1].total == 4
    assert all(p.failed == 0 and 0 <= p.running <= 2 for p in seen)
    for r in rows:
        assert r["peak_base_strain_ratio"] == pytest.approx(r["peak_base_strain"] / 8e-4)
        assert r["f_ss_over_f_ins"] == pytest.approx(r["support.frequency_hz"] / 5.13, rel=1e-3)
    with open(tmp_path / "results.csv") as fh:
        table = list(csv.reader(fh))
    head = table[0]
    assert head[:3] == ["support.damping_ratio", "support.frequency_hz", "status"]
    for col in ("peak_base_strain", "peak_base_strain_ratio",
                "accuracy.insulator.base_strain.rms_error_pct", "peaks.hybrid.support.abs_acc"):
        assert col in head
    assert len(table) == 5
    assert float(table[1][head.index("peak_base_strain")]) == pytest.approx(
        rows[0]["peak_base_strain"], rel=1e-8)
    assert (tmp_path / "sweep.png").read_bytes()[:8] == PNG
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["cases"] == 4 and meta["completed"] == 4
    assert meta["motion"]["scaled_to_pga_g"] == 0.2          # the lab's sweep default
    assert "4 of 4 cases completed" in format_sweep(rows, list(grid))


def test_in_process_sweep_with_the_generic_plot(tmp_path):
    rows = run_sweep("jhu-4story", {"table.highpass_hz": [0.3, 0.5]}, workers=1,
                     out_dir=tmp_path, duration=1.0, ideal=True)
    assert [r["table.highpass_hz"] for r in rows] == [0.3, 0.5]
    assert all(r["status"] == "completed" for r in rows)
    assert (tmp_path / "sweep.png").read_bytes()[:8] == PNG


@pytest.mark.slow
def test_the_seeds_parametric_study_on_the_virtual_lab(tmp_path):
    """Seed 003, Fig. 7: 3 damping ratios × 12 support frequencies, RTHS on the virtual table.

    A strong-motion window (the first 14 s: 2 s rise, 12 s of the strong part) keeps the
    test short; the report's figure runs the whole 30 s record.
    """
    fs = [round(float(f), 3) for f in np.geomspace(1.9, 10.0, 12)]
    grid = {"support.damping_ratio": [0.01, 0.03, 0.05], "support.frequency_hz": fs}
    rows = run_sweep("berkeley-insulator", grid, out_dir=tmp_path, duration=14.0, seed=1)
    assert all(r["status"] == "completed" for r in rows)
    peaks = {z: np.array([r["peak_base_strain"] for r in rows
                          if r["support.damping_ratio"] == z]) for z in (0.01, 0.03, 0.05)}
    cst = {z: np.array([r["cst_peak_base_strain"] for r in rows
                        if r["support.damping_ratio"] == z]) for z in (0.01, 0.03, 0.05)}
    ratio = np.array(fs) / 5.13
    for z in peaks:
        assert 0.9 <= ratio[np.argmax(peaks[z])] <= 1.3                # seed: ≈ 1.2
        assert np.all(np.abs(peaks[z] / cst[z] - 1) < 0.15)              # RTHS ≈ CST
    spread = peaks[0.01] - peaks[0.05]
    band = (ratio >= 0.8) & (ratio <= 1.25)
    assert spread[band].max() == spread.max()
    assert abs(spread[np.array(fs) > 9]).max() < 0.1 * peaks[0.03][-1]
    assert (tmp_path / "sweep.png").read_bytes()[:8] == PNG


def test_resume_compares_a_request_as_sweep_json_stored_it(tmp_path):
    # sweep.json is strict JSON (a NaN is stored as null): the same request must match it,
    # a different one must not
    from vlab.sweep import _check_resume, _write_json
    request = {"lab": "vrths-benchmark", "pga_g": float("nan"), "grid": {"a": [1, 2]}}
    (tmp_path / "results.csv").write_text("a\n1\n")
    _write_json(tmp_path / "sweep.json", {"request": request})
    _check_resume(tmp_path, request)
    with pytest.raises(InputError, match="--resume: pga_g is 0.1 now but None"):
        _check_resume(tmp_path, {**request, "pga_g": 0.1})
