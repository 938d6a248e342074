"""jhu-4story against closed forms, the reference simulation and the seed's figures."""

import math

import numpy as np
import pytest
from scipy import signal

from vlab.errors import InputError
from vlab.hybrid.structure import damped_modes
from vlab.labs import jhu_4story as jhu
from vlab.labs import get_preset
from vlab.params import ParamSet
from vlab.rehearsal import rehearse


def test_whole_structure_first_mode_closed_form():
    # Uniform shear building: ω_j = 2√(k/m)·sin((2j−1)π/(2(2n+1))); storey dashpots are
    # stiffness-proportional (C = (c/k)K), so ζ_j = (c/k)·ω_j/2. Seed: 1.48 Hz, 1.75 %.
    lab = get_preset("jhu-4story").kind
    s = lab.whole_structure(ParamSet(lab.PARAMS))
    f, z = damped_modes(s.M, s.C, s.K)
    w1 = 2 * math.sqrt(5e4 / 70) * math.sin(math.pi / 18)
    assert f[0] == pytest.approx(w1 / (2 * math.pi), rel=1e-9)  # |λ|/2π
    assert z[0] == pytest.approx(187 / 5e4 * w1 / 2, rel=1e-9)
    assert round(f[0], 2) == 1.48 and round(100 * z[0], 2) == pytest.approx(1.74, abs=0.011)


def test_ideal_loading_reproduces_the_reference_within_one_percent():
    r = rehearse("jhu-4story", ideal=True, seed=3)
    assert r.status == "completed"
    for name, acc in r.accuracy.items():
        assert acc["rms_error_pct"] < 1.0, name


def test_ideal_error_converges_with_the_loop_step():
    # explicit coupling + central difference: second order in Δt (error ratio ≈ 4 per halving)
    e = [rehearse("jhu-4story", ideal=True, duration=8, overrides={"loop.rate_hz": rate})
         .accuracy["floor4.abs_acc"]["rms_error_pct"] for rate in (1000, 2000)]
    assert 2.5 < e[0] / e[1] < 6.0


@pytest.mark.parametrize("rate", [1024, 2048, 4096])
def test_power_of_two_rates_run(rate):
    r = rehearse("jhu-4story", ideal=True, duration=2, overrides={"loop.rate_hz": rate})
    assert r.status == "completed"
    assert r.report["timing"]["dt_control_s"] == pytest.approx(1 / rate)
    assert r.accuracy["floor4.abs_acc"]["rms_error_pct"] < 1.0


def test_physics_step_must_divide_the_control_step():
    with pytest.raises(InputError, match="does not divide"):
        rehearse("jhu-4story", duration=1, overrides={"loop.dt_physics_s": 3e-4})


@pytest.mark.slow
def test_realistic_rehearsal_meets_the_seed_figures():
    comp = rehearse("jhu-4story", seed=1)
    none = rehearse("jhu-4story", seed=1, compensator="none")
    assert comp.status == none.status == "completed"
    d_comp = comp.report["tracking"]["force"]["delay_ms"]
    d_none = none.report["tracking"]["force"]["delay_ms"]
    assert abs(d_comp) <= 4.0          # the seed's compensated figure
    assert d_none > abs(d_comp) + 1.0  # compensation removes a real lag
    # seed: 13 % against the reference driven by the achieved table motion
    assert comp.accuracy["floor4.abs_acc"]["rms_error_pct"] <= 13.0
    assert "floor4.abs_acc" in comp.report["accuracy_vs_target_motion"]
    # (its real-time factor is timed in benchmarks/, not asserted here: wall clock)


def test_accuracy_is_against_the_whole_structure_under_the_achieved_table_motion():
    """README: `accuracy` compares with the whole structure driven by the acceleration the
    table actually produced; `accuracy_vs_target_motion` with it under the target motion."""
    r = rehearse("jhu-4story", seed=1, duration=5.0)
    rec = r.record
    lab = get_preset("jhu-4story").kind
    s = lab.whole_structure(ParamSet(lab.PARAMS))
    n = s.M.shape[0]
    # the whole structure as a state space, solved by scipy (first-order hold): independent
    # of vlab's own recursion; outputs the relative displacements and absolute accelerations
    mk, mc = np.linalg.solve(s.M, s.K), np.linalg.solve(s.M, s.C)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-mk, -mc]])
    B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
    C = np.block([[np.eye(n), np.zeros((n, n))], [-mk, -mc]])
    dt = r.report["timing"]["dt_control_s"]
    for prefix, drive in (("reference", np.concatenate([[0.0], rec["table.acc_true"]])),
                          ("reference_target", None)):
        if drive is None:
            drive = np.concatenate([[0.0], rec["ground_acc"]])
        y = signal.lsim((A, B, C, np.zeros((2 * n, 1))), drive, dt * np.arange(len(drive)))[1][1:]
        for i in range(n):
            for j, what in ((i, "disp"), (n + i, "abs_acc")):
                got = rec[f"{prefix}.floor{i + 1}.{what}"]
                # the same exact solution by another method: round-off of the peak
                assert np.max(np.abs(got - y[:, j])) < 1e-8 * np.max(np.abs(y[:, j])), (prefix, i, what)
    # and the report's two accuracies are those comparisons, not the same one twice
    for key, prefix in (("accuracy", "reference"), ("accuracy_vs_target_motion", "reference_target")):
        for name, acc in r.report[key].items():
            h, ref = rec[f"hybrid.{name}"], rec[f"{prefix}.{name}"]
            want = 100 * np.sqrt(np.mean((h - ref) ** 2)) / np.sqrt(np.mean(ref ** 2))
            assert acc["rms_error_pct"] == pytest.approx(want, abs=1e-3), (key, name)
    # the table's own tracking error is what the fair comparison leaves out (measured 2.9 %
    # against 14.4 % for floor 4's acceleration over these 5 s)
    assert (r.accuracy["floor4.abs_acc"]["rms_error_pct"]
            < 0.5 * r.report["accuracy_vs_target_motion"]["floor4.abs_acc"]["rms_error_pct"])


@pytest.mark.slow
def test_decoupling_controller_removes_99_percent_of_the_table_force_interaction():
    # Seed 001, Fig. 3: a table displacement step, zero force reference; 425 N → 4 N.
    # 5 mm: the table actuator reaches half its supply pressure (its valve's square-root
    # law matters) and the interaction (≈ 190 N) stands well above the load cell's noise
    # (0.5 N RMS; the measured peak has a floor of ≈ 1.6 N).
    lab = jhu.shipped_lab()
    p = ParamSet(lab.PARAMS)
    without = jhu.interaction_step_test(lab, p, decoupling=False, step_m=0.005)
    with_cd = jhu.interaction_step_test(lab, p, decoupling=True, step_m=0.005)
    assert without.peak_measured_n > 150.0
    assert with_cd.peak_physical_n < 0.005 * without.peak_physical_n   # measured: 0.34 %
    assert with_cd.peak_measured_n < 0.01 * without.peak_measured_n    # measured: 0.87 %
    # the force settles back to zero (C_f's integral action through the valve)
    assert np.abs(without.physical_n[-100:]).max() < 0.02 * without.peak_physical_n


@pytest.mark.slow
def test_decoupling_controller_works_with_the_table_under_tvc():
    # C_D models the table valve's flow from its signal u_d, whichever controller makes it:
    # TVC (the default) moves the table by the same valve, so the same decoupler applies.
    # Measured: 90.6 N without C_D, 0.69 N with it (0.76 %; PID: 0.34 %). Bound 2 %.
    lab = jhu.shipped_lab()
    p = ParamSet(lab.PARAMS)
    without = jhu.interaction_step_test(lab, p, decoupling=False, step_m=0.005, control="tvc")
    with_cd = jhu.interaction_step_test(lab, p, decoupling=True, step_m=0.005, control="tvc")
    assert without.peak_physical_n > 50.0
    assert with_cd.peak_physical_n < 0.02 * without.peak_physical_n


def test_interlock_stops_and_keeps_histories(tmp_path):
    from vlab.report import write_outputs
    r = rehearse("jhu-4story", seed=1, overrides={"table.stroke": 0.004})
    assert r.status == "aborted"
    assert "actuator 'table' stroke limit 0.004 m exceeded at t=" in r.abort_reason
    n = r.record.n
    assert 0 < n < 20000
    write_outputs(r, tmp_path)
    rows = (tmp_path / "histories.csv").read_text().splitlines()
    assert len(rows) == n + 1
    assert np.isfinite(r.record["hybrid.floor4.abs_acc"]).all()


@pytest.mark.parametrize("name", ["smith", "model-based"])
def test_compensators_that_need_a_transfer_function_fit_the_identified_force_loop(name):
    """The force channel's model is a measured response: smith and model-based fit one (no crash)."""
    from vlab.rehearsal import rehearse
    r = rehearse("jhu-4story", seed=1, duration=4.0, compensator=name)
    assert r.status == "completed"
    assert r.report["tracking"]["force"]["rms_error_pct"] < 30.0
