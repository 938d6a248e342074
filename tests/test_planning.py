"""vlab.planning: virtual identification and stability prediction, against closed forms and
time-domain runs."""

import csv
import json

import numpy as np
import pytest
from scipy import linalg

from vlab.errors import InputError
from vlab.hybrid.structure import shear_building
from vlab.params import ParamSet
from vlab.labs.jhu_4story import interface_impedance, shipped_lab
from vlab.planning import identify_lab, stability_lab
from vlab.rehearsal import rehearse
from vlab.stability import _quadratic_eigs, growth_rate


# --- vrths-benchmark ----------------------------------------------------------
@pytest.fixture(scope="module")
def vrths_none():
    return stability_lab("vrths-benchmark", compensator="none", n_samples=40)


def test_vrths_case1_predicted_unstable_uncompensated(vrths_none):
    s = vrths_none
    # LABS.md: critical pure delay ≈ 14.6 ms (Case 1); the plant lags ≈ 24 ms
    assert s["critical_delay_ms"] == pytest.approx(14.64, abs=0.05)
    assert s["critical_frequency_hz"] == pytest.approx(3.587, abs=0.01)
    assert s["expected_delay_ms"] == pytest.approx(23.7, abs=1.0)
    assert s["stable"] is False and s["margin_ms"] < -7.0
    assert "pure delay" in s["assumptions"] and "Monte Carlo" in s["assumptions"]
    assert s["stable_with_plant_model"] is False and s["delay_margin_with_plant_ms"] == 0.0
    mc = s["monte_carlo"]
    assert mc["n_samples"] == 40 and mc["probability_unstable"] == 1.0
    # k_e σ = 50 kN/m moves τ_cr by ≈ 3.4 % per σ (τ_cr ∝ roughly 1/k_e)
    assert 0.2 < mc["critical_delay_ms"]["std"] < 1.0
    assert mc["expected_delay_ms"]["mean"] == pytest.approx(23.7, abs=1.0)


def test_vrths_seed_draws_the_rehearsed_plant_and_seeds_the_monte_carlo(vrths_none):
    a = stability_lab("vrths-benchmark", compensator="none", n_samples=5, seed=2)
    b = stability_lab("vrths-benchmark", compensator="none", n_samples=5, seed=2)
    assert a["monte_carlo"] == b["monte_carlo"]
    assert a["plant"]["sampled"] is True and vrths_none["plant"]["sampled"] is False
    assert a["monte_carlo"]["critical_delay_ms"] != vrths_none["monte_carlo"]["critical_delay_ms"]
    # the same plant as ``rehearse --seed 2`` (the first draws of that generator)
    r = rehearse("vrths-benchmark", seed=2, duration=0.05)
    assert r.report["plant"]["k_e"] == pytest.approx(a["plant"]["k_e"], rel=1e-6)


@pytest.mark.parametrize("factor, stops", [(0.8, False), (1.2, True)])
def test_vrths_critical_delay_against_time_domain_runs(vrths_none, factor, stops):
    """An ideal actuator with an exact pure delay: stable below, unstable above τ_cr."""
    tau = vrths_none["critical_delay_ms"]
    r = rehearse("vrths-benchmark", compensator="none", duration=8,
                 overrides={"actuator.model": "pure-delay", "actuator.delay_ms": factor * tau})
    assert (r.status == "aborted") == stops, r.abort_reason
    es, ed = r.record["interface.spurious_energy"], r.record["interface.energy_dissipated"]
    if stops:
        assert r.abort_reason.startswith("instability")
        assert es[-1] > ed[-1]
    else:
        # the energy ratio of the loop settles at τ/τ_cr (the monitor's premise)
        assert es[-1] / ed[-1] == pytest.approx(factor, abs=0.05)


def test_vrths_default_compensator_predicted_stable():
    s = stability_lab("vrths-benchmark", n_samples=3)
    assert s["compensator"] == "ats"
    assert s["stable"] is True and abs(s["expected_delay_ms"]) < 2.0
    # the margin is the critical delay less the expected one; README: "margin ≈ 14 ms"
    # (measured 13.70 ms): ±1 ms, twice the figure's rounding
    assert s["margin_ms"] == pytest.approx(s["critical_delay_ms"] - abs(s["expected_delay_ms"]),
                                           rel=1e-9)
    assert s["margin_ms"] == pytest.approx(14.0, abs=1.0)
    assert s["monte_carlo"]["n_expected"] == 3
    assert s["monte_carlo"]["probability_unstable"] == 0.0
    assert s["closed_loop_check"] == {"duration_s": 2.0, "status": "completed",
                                      "abort_reason": None, "predicted_stable": True}


@pytest.mark.parametrize("order, runs", [(1, True), (2, False)])
def test_the_closed_loop_check_overrules_a_stable_prediction_the_run_refutes(order, runs):
    """A pure 2-ms delay at 4096 Hz: extrapolating 8.2 samples ahead, order 2 multiplies the
    Nyquist component by |(x+1)(x+2)/2 + x(x+2) + x(x+1)/2| = 168 (x = 8.19) and the specimen's
    inertia feeds it back to the explicit integrator; order 1 by 2x+1 = 17. The linear
    prediction (one pure delay, the compensator measured over the motion's band) calls both
    stable; the run of the planned test decides."""
    from vlab.controllers.polynomial import PolynomialExtrapolation
    s = stability_lab("vrths-benchmark", n_samples=2, compensator=PolynomialExtrapolation(order),
                      overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 2.0})
    check = s["closed_loop_check"]
    assert check["predicted_stable"] is True and s["margin_ms"] > 10.0
    assert s["stable"] is runs and (check["status"] == "completed") is runs
    if not runs:
        assert "stroke limit" in check["abort_reason"] and "t=0.0" in check["abort_reason"]


def test_identify_vrths_writes_frf_model_and_bode(tmp_path):
    res = identify_lab("vrths-benchmark", tmp_path)
    with open(tmp_path / "frf.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["freq_hz", "magnitude", "phase_deg", "coherence"]
    f = np.array([float(r[0]) for r in rows[1:]])
    assert f[0] == 0 and f[-1] >= 100
    model = json.loads((tmp_path / "model.json").read_text())
    assert len(model["numerator"]) == 1 and len(model["denominator"]) == 6
    assert model["mean_phase_delay_ms"] == pytest.approx(24.0, abs=1.0)
    assert model["equivalent_delay_ms"] > 10
    assert model["static_gain"] == pytest.approx(1.0, abs=0.02)
    assert model["closed_form_error_pct"] < 5.0
    assert "benchmark plant" in model["assumptions"] and res["assumptions"] == model["assumptions"]
    assert (tmp_path / "bode.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert res["files"]["model"].endswith("model.json")


# --- jhu-4story (force-based partition) --------------------------------------
def test_jhu_characteristic_equation_at_zero_delay_is_the_whole_building():
    m, k, c = 70.0, 5e4, 187.0
    q = interface_impedance(shipped_lab())
    whole = shear_building([m] * 4, [k] * 4, [c] * 4)
    lam = _quadratic_eigs(whole.M, whole.C, whole.K)
    dp = m * lam ** 2 + c * lam + k
    scale = m * np.abs(lam) ** 2 + k        # (one root is also the bare storey's: dp ≈ 0)
    assert np.max(np.abs(dp + q(lam)) / scale) < 1e-9


def _jhu_delayed_free_response(tau, t_end=20.0, per=16):
    """Storey 1 with the computed storeys' force delayed by τ (method of steps, exact
    propagation, force linear between samples); independent of vlab.stability."""
    m, k, c = 70.0, 5e4, 187.0
    comp = shear_building([m] * 3, [k] * 3, [c] * 3)
    Mi = np.linalg.inv(comp.M)
    # z = [x1, y1..3, v1, ẏ1..3]; ẍ1 = (f_del − c v1 − k x1)/m; ÿ = −M⁻¹(C ẏ + K y) − ι ẍ1
    A = np.zeros((8, 8))
    A[:4, 4:] = np.eye(4)
    A[4, 0], A[4, 4] = -k / m, -c / m
    A[5:, 1:4] = -Mi @ comp.K
    A[5:, 5:] = -Mi @ comp.C
    A[5:, 0] = k / m
    A[5:, 4] = c / m
    B = np.zeros(8)
    B[4] = 1 / m
    B[5:] = -1 / m
    fvec = np.zeros(8)
    fvec[1], fvec[5] = k, c
    h = tau / per
    aug = np.zeros((10, 10))
    aug[:8, :8], aug[:8, 8], aug[8, 9] = A * h, B * h, 1.0
    E = linalg.expm(aug)
    Phi, G1 = E[:8, :8], E[:8, 9]
    G0 = E[:8, 8] - G1
    nt = int(t_end / h) + 1
    z = np.zeros((nt, 8))
    z[0, 0] = 1e-3
    f = np.zeros(nt)
    f[0] = fvec @ z[0]
    for i in range(nt - 1):
        fa = f[i - per] if i >= per else 0.0
        fb = f[i + 1 - per] if i + 1 >= per else 0.0
        z[i + 1] = Phi @ z[i] + G0 * fa + G1 * fb
        f[i + 1] = fvec @ z[i + 1]
    return np.arange(nt) * h, z[:, :4]


@pytest.fixture(scope="module")
def jhu_none():
    return stability_lab("jhu-4story", compensator="none")


def test_jhu_force_partition_critical_delay(jhu_none):
    s = jhu_none
    assert s["critical_delay_ms"] == pytest.approx(13.77, abs=0.05)
    assert s["critical_frequency_hz"] == pytest.approx(6.55, abs=0.02)  # near the 3rd mode
    assert s["monte_carlo"] is None
    # the force loop lags ≈ 3.8 ms: stable, and the direct check with the identified
    # loop agrees with the delay comparison within the loop's non-delay dynamics
    assert s["stable"] is True and s["stable_with_plant_model"] is True
    assert s["delay_margin_with_plant_ms"] == pytest.approx(s["margin_ms"], abs=1.0)
    assert "pure delay on the interface force" in s["assumptions"] and "'none'" in s["assumptions"]


@pytest.mark.parametrize("factor, grows", [(0.8, False), (1.2, True)])
def test_jhu_critical_delay_against_time_domain(jhu_none, factor, grows):
    t, x = _jhu_delayed_free_response(factor * jhu_none["critical_delay_ms"] * 1e-3)
    sigma = growth_rate(t, x, window=1.0)
    assert (sigma > 0) == grows and abs(sigma) > 0.05


def test_jhu_compensated_force_loop_is_predicted_stable():
    s = stability_lab("jhu-4story")
    assert s["compensator"] == "pseudo-inverse"
    assert s["stable"] is True and abs(s["expected_delay_ms"]) < 2.0


def test_identify_jhu_force_loop_writes_the_three_files(tmp_path):
    res = identify_lab("jhu-4story", tmp_path)
    assert res["channel"] == "force"
    assert {p.name for p in tmp_path.iterdir()} >= {"frf.csv", "model.json", "bode.png"}
    model = json.loads((tmp_path / "model.json").read_text())
    assert model["equivalent_delay_ms"] == pytest.approx(model["mean_phase_delay_ms"], abs=1.0)
    assert model["static_gain"] == pytest.approx(1.0, abs=0.05)
    assert model["fit_error_pct"] < 5.0
    assert "force command -> load cell" in model["assumptions"] and res["assumptions"]


@pytest.mark.parametrize("lab, words", [
    ("jhu-4story", "first computed storey's restoring force"),
    ("vrths-benchmark", "m_e a + c_e v + k_e x"),
    ("examples/two_actuator_frame/two_actuator_frame.toml", "M_s x'' + C_s x' + K_s x"),
])
def test_plan_states_the_labs_own_assumptions(lab, words, capsys):
    """``vlab plan`` prints what the lab's demand prediction assumes (not the protocol's default)."""
    from pathlib import Path

    from vlab.cli import main
    path = Path(__file__).resolve().parents[1] / lab if lab.endswith(".toml") else lab
    assert main(["plan", str(path), "--duration", "2", "--no-stability"]) == 0
    out = capsys.readouterr().out
    assert "assumes     " in out and words in out


# --- errors --------------------------------------------------------------------
def test_bad_inputs_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="unknown lab"):
        stability_lab("nope")
    with pytest.raises(InputError, match="n_samples"):
        stability_lab("vrths-benchmark", n_samples=1)
    with pytest.raises(InputError, match=r"closed-loop check -1 s: expected a duration >= 0 s"):
        stability_lab("vrths-benchmark", closed_loop_s=-1)
    with pytest.raises(InputError, match="unknown compensator"):
        stability_lab("vrths-benchmark", compensator="magic")
    with pytest.raises(InputError, match="unknown parameter"):
        identify_lab("vrths-benchmark", tmp_path, overrides={"nope": 1})


def test_public_names_are_documented():
    """Every parameter of vlab.planning's public functions has a numpydoc entry."""
    import inspect
    import re

    import vlab.planning
    missing = []
    for name in vlab.planning.__all__:
        fn = getattr(vlab.planning, name)
        doc = inspect.getdoc(fn) or ""
        for p in inspect.signature(fn).parameters.values():
            if not re.search(rf"^\s*{re.escape(p.name)}\b[^\n]*:", doc, re.M) and \
                    not re.search(rf"^\s*(\w+, )*{re.escape(p.name)}(, \w+)* :", doc, re.M):
                missing.append(f"{name}: {p.name}")
    assert not missing
