"""vlab iterate: offline drive iteration of a shake table, with the hybrid loop running.

Tolerances: the table's acceleration RMS error over the motion's band
(:mod:`vlab.table_fidelity`: 1–95 % of the target's energy) is asked to reach
5 % (the issue's figure; the iteration reaches about 2 % on jhu-4story and 1 %
on the example table, so 5 % leaves room for records the tests do not have)
within 5 corrections, on the default motion and on a synthetic one drawn for
the test. Every play of the iteration draws new sensor noise, and the check
plays the drive on a noise realisation the iteration did not see.

berkeley-insulator (the table with the insulator alone, IEEE 693 motions,
two seeds): 7.3 / 5.6 % → 0.3 % in 4 corrections; asked ≤ 1.5 % (five times
what is reached: another record, another noise). The 5 %-damped spectrum
ratio achieved/target over the band: 0.999–1.175 / 0.999–1.139 before,
0.99–1.003 after; asked within 0.95–1.05 (the seed's Fig. 8 error the
feed-forward compensator leaves is +17 %). IEEE 693 (2 %-damped TRS over the
High RRS, 1–33 Hz): the TRS must envelop the RRS (min ≥ 1; the motions are
matched to 1.03 × RRS, so this holds while the table is within 3 %); above, we
ask max ≤ 1.5 (the margin vlab's ieee693 generator allows): before 1.61–1.69,
after 1.2–1.35.

ub-3story (online reference, hybrid loop running, two motions): the table
already tracks its online reference to ~2 % in band (velocity and spool-lag
feed-forward), 1.9–2.3 % → 0.6–1.7 %; asked ≤ 0.85 × before.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.iterate import DriveLimitExceeded, iterate, plan_drive
from vlab.labs import get_preset
from vlab.labs.shake_table.specimen import actuator_specs
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

from tests.support_lab import support_lab

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _spec():
    lab = get_preset("jhu-4story").kind
    return actuator_specs(lab.cfg, ParamSet(lab.PARAMS, {}))[0]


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


@pytest.mark.parametrize("lab, stroke", [("berkeley-insulator", 0.03), ("ub-3story", 0.03)])
def test_a_computed_support_table_too_short_stops_before_the_first_play(lab, stroke):
    """The ground part's reference is planned before anything is played (berkeley's needs
    0.045 m, ub's 0.043 m of table): a 30 mm stroke stops with the limit named."""
    with pytest.raises(DriveLimitExceeded) as exc:
        iterate(lab, overrides={"table.stroke": stroke})
    assert exc.value.limit == "table.stroke" and f"capacity {stroke:g} m" in str(exc.value)


def test_ub_the_identification_drive_is_planned_with_the_loop_running():
    """ub-3story's first play needs 43.4 mm of its table (the ground part and the computed
    state); the identification adds noise of half that displacement, planned on top of the
    first play's command: 48.2 mm. With 46 mm the first play runs, then the iteration stops
    before the identification, naming the stroke."""
    with pytest.raises(DriveLimitExceeded) as exc:
        iterate("ub-3story", overrides={"table.stroke": 0.046}, iterations=1)
    assert exc.value.limit == "table.stroke" and "the identification drive" in str(exc.value)


@pytest.mark.parametrize("lab, key", [("berkeley-insulator", "table.model"),
                                      ("ub-3story", "table.model")])
def test_a_pure_delay_table_is_refused(lab, key):
    with pytest.raises(InputError, match="pure-delay"):
        iterate(lab, overrides={key: "pure-delay"})


def test_duration_cuts_the_motion_and_the_drive_plays_with_the_same_duration(tmp_path):
    """`--duration T`: the drive has the cut motion's samples; `rehearse --duration T --drive`
    plays it, the full motion refuses it (exit 2 at the CLI: test_drive.py)."""
    res = iterate("ub-3story", duration=4.0, iterations=1, out=tmp_path)
    assert len(res["drive"]) == 4001
    row = res["iterations"][1]
    assert row["table_rms_error_pct"] == row["band_tracking"]["rms_error_pct"]
    assert {"table_peak_error_pct", "delay_ms", "spectrum_ratio"} <= set(row)
    played = rehearse("ub-3story", duration=4.0, drive=str(tmp_path / "drive.csv"))
    assert played.status == "completed" and played.report["drive"]["path"]
    with pytest.raises(InputError, match="4001 samples"):
        rehearse("ub-3story", drive=str(tmp_path / "drive.csv"))


def test_ub_without_a_ground_part_is_refused_before_any_play():
    with pytest.raises(InputError, match="no ground part"):
        iterate("ub-3story", overrides={"partition.alpha_l": 0.0, "partition.alpha_p": 0.0})


def test_iterations_out_of_range_are_refused():
    with pytest.raises(InputError, match="--iterations"):
        iterate("jhu-4story", iterations=0)


def test_cli_berkeley_stroke_stop_in_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "vlab", "iterate", "berkeley-insulator", "--set",
                        "table.stroke=0.03", "--out", str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 3
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "table.stroke" in lines[0] and "Traceback" not in p.stderr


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


def _best(res):
    return res["iterations"][res["best_iteration"]]


@pytest.mark.slow
def test_berkeley_ieee693_table_alone_reaches_the_rrs_envelope_and_the_drive_helps_the_rths(tmp_path):
    """The conventional test on the table with the insulator (default IEEE 693 motion), then the
    drive played as the ground part of the hybrid test: the insulator's base strain against the
    virtual conventional test improves (22.5 → 11.9 % RMS; asked below 0.75 × before)."""
    res = iterate("berkeley-insulator", iterations=4, out=tmp_path)
    assert res["mode"] == "table-alone"
    first, best = res["iterations"][0], _best(res)
    assert first["band_tracking"]["rms_error_pct"] > 5.0
    assert first["spectrum_ratio"]["max"] > 1.1 and first["ieee693"]["trs_over_rrs_max"] > 1.5
    assert best["band_tracking"]["rms_error_pct"] <= 1.5
    assert 0.95 <= best["spectrum_ratio"]["min"] and best["spectrum_ratio"]["max"] <= 1.05
    env = best["ieee693"]
    assert env["band_hz"] == [1.0, 33.0] and env["damping"] == 0.02
    assert 1.0 <= env["trs_over_rrs_min"] and env["trs_over_rrs_max"] <= 1.5
    assert set(best["plan"]) == {"table.stroke", "table.velocity", "table.force", "table.oil_flow"}
    key = "insulator.base_strain"
    hyb = res["hybrid_test"]
    before = hyb["without_drive"]["accuracy"][key]["rms_error_pct"]
    assert hyb["with_drive"]["accuracy"][key]["rms_error_pct"] < 0.75 * before
    played = rehearse("berkeley-insulator", drive=str(tmp_path / "drive.csv"))
    assert played.report["accuracy"][key]["rms_error_pct"] == pytest.approx(
        hyb["with_drive"]["accuracy"][key]["rms_error_pct"], abs=0.05)
    # (the file's 9 digits move the quantised sensors' counts now and then: 11.924 vs 11.926)


@pytest.mark.slow
def test_berkeley_another_ieee693_record_too():
    res = iterate("berkeley-insulator", seed=2, iterations=4,
                  motion="synthetic:ieee693?level=high&damping=0.02&f_min=1&seed=2")
    best = _best(res)
    assert res["iterations"][0]["band_tracking"]["rms_error_pct"] > 4.0
    assert best["band_tracking"]["rms_error_pct"] <= 1.5
    assert 0.95 <= best["spectrum_ratio"]["min"] and best["spectrum_ratio"]["max"] <= 1.05
    assert 1.0 <= best["ieee693"]["trs_over_rrs_min"] and best["ieee693"]["trs_over_rrs_max"] <= 1.5


@pytest.mark.slow
@pytest.mark.parametrize("motion", [None, "synthetic:kanai-tajimi?duration=15&seed=3"])
def test_ub_iterates_against_its_online_reference_with_the_loop_running(motion):
    res = iterate("ub-3story", motion=motion, iterations=4)
    assert res["mode"] == "online" and 0.0 < res["drive_weight"] <= 1.0
    first, best = res["iterations"][0], _best(res)
    assert res["best_iteration"] >= 1
    assert best["band_tracking"]["rms_error_pct"] <= 0.85 * first["band_tracking"]["rms_error_pct"]
    for row in res["iterations"]:
        assert row["status"] == "completed" and "floor2.disp" in row["accuracy"]
        assert set(row["plan"]) == {"table.stroke", "table.velocity", "table.force",
                                    "table.oil_flow"}


@pytest.mark.slow
def test_a_lab_file_with_a_computed_support_iterates_its_table_alone(tmp_path):
    """frame_on_table with the LAB_GUIDE's support under it: the table with the frame alone
    (15 % → about 1 % in 3 corrections); asked ≤ 5 % as for the examples without a support."""
    lab = support_lab(tmp_path)
    res = iterate(str(lab), iterations=3, overrides={"table.control": "pid"})   # from PID's 15 %
    assert res["mode"] == "table-alone"
    assert res["iterations"][0]["band_tracking"]["rms_error_pct"] > 10.0
    assert _best(res)["band_tracking"]["rms_error_pct"] <= 5.0
