"""vlab iterate: offline drive iteration of a shake table, with the hybrid loop running.

Tolerances: the table's acceleration RMS error over the motion's band
(:mod:`vlab.table_fidelity`: 1–95 % of the target's energy) is asked to reach
5 % (the issue's figure; the iteration reaches about 2 % on jhu-4story and 1 %
on the example table, so 5 % leaves room for records the tests do not have)
within 5 corrections, on the default motion and on a synthetic one drawn for
the test. Every play of the iteration draws new sensor noise, and the check
plays the drive on a noise realisation the iteration did not see.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.iterate import DriveLimitExceeded, iterate, plan_drive
from vlab.labs import jhu_4story as jhu
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _spec():
    return jhu.actuator_specs(ParamSet(jhu.PARAMS, {}))[0]


def test_plan_drive_names_the_first_limit_a_drive_exceeds():
    spec = _spec()
    dt = 1e-3
    t = np.arange(2001) * dt
    ok = 0.5 * spec.stroke_m * np.sin(2 * np.pi * t)
    ratios = plan_drive(spec, ok, np.zeros_like(t), dt, "this drive")
    assert ratios["table.stroke"] == pytest.approx(0.5, abs=1e-3)
    with pytest.raises(DriveLimitExceeded) as exc:
        plan_drive(spec, 1.2 * spec.stroke_m * np.sin(2 * np.pi * t), np.zeros_like(t), dt,
                   "iteration 3's drive")
    assert exc.value.limit == "table.stroke" and "iteration 3's drive" in str(exc.value)
    fast = 0.1 * spec.stroke_m * np.sin(2 * np.pi * 200 * t)     # small stroke, too fast
    with pytest.raises(DriveLimitExceeded) as exc:
        plan_drive(spec, fast, np.zeros_like(t), dt, "d")
    assert exc.value.limit in ("table.velocity", "table.oil_flow")


def test_a_table_too_short_for_the_motion_stops_before_the_first_play():
    with pytest.raises(DriveLimitExceeded) as exc:
        iterate("jhu-4story", overrides={"table.stroke": 0.01})
    assert exc.value.limit == "table.stroke"
    assert "capacity 0.01 m" in str(exc.value)


def test_a_lab_without_a_table_is_refused():
    with pytest.raises(InputError, match="no shake table"):
        iterate("vrths-benchmark")


@pytest.mark.parametrize("lab", ["berkeley-insulator", "ub-3story"])
def test_a_table_that_follows_a_computed_support_is_refused_before_any_play(lab):
    with pytest.raises(InputError, match="follows a computed support"):
        iterate(lab)


def test_iterations_out_of_range_are_refused():
    with pytest.raises(InputError, match="--iterations"):
        iterate("jhu-4story", iterations=0)


def test_cli_help_and_the_stroke_stop_in_one_line(tmp_path):
    h = subprocess.run([sys.executable, "-m", "vlab", "iterate", "--help"], capture_output=True,
                       text=True, timeout=120)
    assert h.returncode == 0 and "--iterations" in h.stdout and "drive.csv" in h.stdout
    p = subprocess.run([sys.executable, "-m", "vlab", "iterate", "jhu-4story", "--set",
                        "table.stroke=0.01", "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 3
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "table.stroke" in lines[0] and "Traceback" not in p.stderr


@pytest.mark.slow
def test_jhu_default_motion_reaches_5_per_cent_and_the_drive_plays_it(tmp_path):
    """From the PID table (``table.control = pid``; TVC, the default, starts at 3.9 %:
    tests/labs/test_jhu_4story_tvc.py): 23.8 % → about 2 % in 2–4 corrections; `rehearse
    --drive` on the default seed (noise the iteration never saw): ≤ 5 % too, the delay under
    1 ms (from 7.2), and floor 4 closer to the target-motion reference than with the plain
    reference (15.1 %)."""
    pid = {"table.control": "pid"}
    res = iterate("jhu-4story", iterations=5, out=tmp_path, overrides=pid)
    rows = res["iterations"]
    assert rows[0]["band_tracking"]["rms_error_pct"] > 15.0
    best = rows[res["best_iteration"]]
    assert 1 <= res["best_iteration"] <= 5
    assert best["band_tracking"]["rms_error_pct"] <= 5.0
    body = json.loads((tmp_path / "iterate.json").read_text())
    assert {"rms_error_pct", "peak_error_pct", "delay_ms"} <= set(body["iterations"][1]["band_tracking"])
    assert {"min", "max", "band_hz"} <= set(body["iterations"][1]["spectrum_ratio"])
    assert (tmp_path / "iterate.png").stat().st_size > 1000
    played = rehearse("jhu-4story", drive=str(tmp_path / "drive.csv"), overrides=pid)
    tf = played.report["table_fidelity"]["vs_table_target"]
    assert tf["rms_error_pct"] <= 5.0 and abs(tf["delay_ms"]) < 1.0
    before = rows[0]["accuracy_vs_target_motion"]["floor4.disp"]["rms_error_pct"]
    after = played.report["accuracy_vs_target_motion"]["floor4.disp"]["rms_error_pct"]
    assert after < before - 3.0


@pytest.mark.slow
def test_jhu_a_synthetic_motion_reaches_5_per_cent():
    res = iterate("jhu-4story", motion="synthetic:kanai-tajimi?duration=12", seed=3, iterations=5,
                  overrides={"table.control": "pid"})
    assert res["iterations"][0]["band_tracking"]["rms_error_pct"] > 10.0
    assert res["iterations"][res["best_iteration"]]["band_tracking"]["rms_error_pct"] <= 5.0


@pytest.mark.slow
@pytest.mark.parametrize("example", ["frame_on_table", "frame_on_table_force"])
def test_the_shake_table_kind_iterates_its_table(example):
    """The example tables (TVC): 5 % → about 1 %; the spectrum ratio inside 0.9–1.1 over the band."""
    res = iterate(str(EXAMPLES / example / f"{example}.toml"), iterations=5)
    best = res["iterations"][res["best_iteration"]]
    assert best["band_tracking"]["rms_error_pct"] <= 5.0
    assert 0.9 <= best["spectrum_ratio"]["min"] and best["spectrum_ratio"]["max"] <= 1.1
