"""vrths-benchmark against the benchmark's closed forms and its published figures (LABS.md)."""

import math

import control as ct
import mujoco
import numpy as np
import pytest

from vlab.hybrid.structure import damped_modes
from vlab.identification import _evaluate
from vlab.labs import get_preset
from vlab.labs import vrths_benchmark as vb
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

# LABS.md: nominal plant parameters of Maghareh, Silva & Dyke (2018)
GAIN, A1B0, A2, A3, B1, B2 = 1.0261, 2.1283e13, 4.2297e6, 3.3, 425.0, 9.9976e4
ME, KE, ZE = 29.13, 1190e3, 0.0097
CE = 2 * ZE * math.sqrt(KE * ME)


def benchmark_g(a3=A3, b1=B1, b2=B2, ke=KE):
    """G = gain·feedback(Gs·feedback(Ga·Gest, a2·s), 1), built block by block."""
    s = ct.tf("s")
    ce = 2 * ZE * math.sqrt(ke * ME)
    gs = A1B0 / (s ** 2 + b1 * s + b2)
    ga = 1 / (s + a3)
    gest = 1 / (ME * s ** 2 + ce * s + ke)
    return GAIN * ct.feedback(gs * ct.feedback(ga * gest, A2 * s), 1)


def params(**kw):
    return ParamSet(vb.shipped_lab().PARAMS, kw)


# --- structure and partition ------------------------------------------------
def test_reference_structure_case1_frequencies_and_damping():
    f, z = damped_modes(*(getattr(vb.whole_structure(params()), a) for a in "MCK"))
    assert f == pytest.approx([3.61, 16.0, 38.1], abs=0.06)       # LABS.md, Case 1
    assert z == pytest.approx([0.05] * 3, abs=1e-9)


@pytest.mark.parametrize("case, mass, zeta", [(1, 1000, 0.05), (2, 1100, 0.04),
                                              (3, 1300, 0.03), (4, 1000, 0.03)])
def test_cases_and_the_numerical_substructure(case, mass, zeta):
    p = params(case=case)
    whole, num = vb.whole_structure(p), vb.numerical_structure(p)
    assert np.diag(whole.M) == pytest.approx([mass] * 3)
    assert damped_modes(whole.M, whole.C, whole.K)[1] == pytest.approx([zeta] * 3, abs=1e-9)
    dM, dC, dK = whole.M - num.M, whole.C - num.C, whole.K - num.K
    expect = np.zeros((3, 3))
    for d, v in ((dM, ME), (dC, CE), (dK, KE)):
        expect[0, 0] = v
        np.testing.assert_allclose(d, expect, rtol=1e-12, atol=1e-9 * v)


# --- the plant and its physical realisation ---------------------------------
def test_plant_tf_is_the_benchmark_composition_and_lags_24_ms():
    g = vb.plant_tf(vb.nominal_plant(params()))
    f = np.linspace(0.1, 60, 300)
    np.testing.assert_allclose(_evaluate(g, f), _evaluate(benchmark_g(), f), rtol=1e-9)
    from vlab.identification import phase_delay
    # LABS.md: "lags ≈ 24 ms (25 ms at 1 Hz, 19 ms at 10 Hz)"
    assert phase_delay(g, 1.0) == pytest.approx(0.025, abs=5e-4)
    assert phase_delay(g, 10.0) == pytest.approx(0.019, abs=5e-4)


def test_physical_mapping_of_the_benchmark_blocks():
    from vlab.labs.displacement.servo import benchmark_gain
    p = params()
    lab = vb.shipped_lab()
    pp = vb.nominal_plant(p)
    spec = lab.actuator_specs(p)[0]
    # oil column stiffness 4β_eA²/V_t is the natural velocity feedback a2
    assert spec.oil_stiffness_n_m == pytest.approx(A2, rel=1e-12)
    # leakage pole 4β_e K_c/V_t = a3
    assert 4 * spec.bulk_modulus_pa * spec.leakage_m3_s_pa / spec.oil_volume_m3 == \
        pytest.approx(A3, rel=1e-12)
    # force capacity A·P_s is the 8900 N limit; Gs DC gain = K_p (Q_max/u_max)(a2/A)
    assert spec.force_capacity_n == pytest.approx(8900.0)
    kp = benchmark_gain(pp.a1b0, pp.a2, pp.b2, p["daq.dac_limit_v"], spec.velocity_capacity_m_s)
    assert kp * spec.rated_flow_m3_s / 3.8 * A2 / spec.piston_area_m2 == \
        pytest.approx(A1B0 / B2, rel=1e-12)
    # the compiled model: the oil column is an integrator actuator with force k_h(s − x)
    m = mujoco.MjSpec.compile(lab.build_physical(p))
    a = m.actuator("actuator")
    assert a.dyntype[0] == mujoco.mjtDyn.mjDYN_INTEGRATOR
    assert a.gainprm[0] == pytest.approx(A2) and a.biasprm[1] == pytest.approx(-A2)
    assert m.body("specimen").mass[0] == pytest.approx(ME)
    assert m.jnt_stiffness[0] == pytest.approx(KE)


def test_servo_valve_step_is_the_exact_second_order_response():
    pp = vb.nominal_plant(params())
    dt = 1 / 4096
    from vlab.labs.displacement.servo import BenchmarkServoValve
    valve = BenchmarkServoValve(pp.b1, pp.b2, 0.0, dt, u_max=3.8, v_max=0.5,
                                   force_capacity=8900.0)
    n = 200
    spool = np.empty(n)
    for k in range(n):
        valve.rate(3.8, 0.0)
        spool[k] = valve.x
    t = dt * np.arange(n + 1)                       # the response starts at t[0] = 0
    _, y = ct.step_response(ct.tf([B2], [1, B1, B2]), t)
    np.testing.assert_allclose(spool, y[1:], atol=1e-9)


def test_plant_frf_identified_on_the_mujoco_setup_matches_the_closed_form():
    p = params()
    ident = vb.identified_plant(p)
    band = ident.frf.band(0.5, 30.0)
    g = _evaluate(benchmark_g(), band.freq_hz)
    rel = np.abs(band.H - g) / np.abs(g)
    assert rel.max() < 0.05            # within a few per cent, 0.5–30 Hz (measured ≈ 2.6 %)
    assert np.median(rel) < 0.025
    assert band.coherence.min() > 0.99
    # and the fitted model is close to the closed form, poles included
    assert ident.fit_error_pct < 3.0
    poles = np.sort(np.abs(ident.tf.poles()))
    np.testing.assert_allclose(poles, np.sort(np.abs(benchmark_g().poles())), rtol=0.06)


@pytest.mark.slow
def test_plant_frf_of_a_drawn_plant_matches_its_closed_form():
    res = vb.identify(params(), seed=7)
    pp = res["plant"]
    g = benchmark_g(pp["a3"], pp["b1"], pp["b2"], pp["k_e"])
    band = res["frf"].band(0.5, 30.0)
    rel = np.abs(band.H - _evaluate(g, band.freq_hz)) / np.abs(_evaluate(g, band.freq_hz))
    assert rel.max() < 0.05
    assert res["closed_form_error_pct"] == pytest.approx(100 * rel.max(), rel=1e-9)


def test_uncertainty_draws_follow_the_published_distributions():
    p = params()
    rng = np.random.default_rng(0)
    d = [vb.draw_plant(p, rng) for _ in range(4000)]
    for name, mean, std in (("a3", A3, 1.3), ("b1", B1, 3.3), ("b2", B2, 3.3e3), ("k_e", KE, 50e3)):
        v = np.array([getattr(x, name) for x in d])
        assert v.mean() == pytest.approx(mean, abs=4 * std / math.sqrt(len(v)) + 0.02 * std)
        assert v.std() == pytest.approx(std, rel=0.06)
    # nominal without a seed, drawn (reproducibly) with one
    assert vb._plant_for_run(p, np.random.default_rng())[1] is False
    a, s1 = vb._plant_for_run(p, np.random.default_rng(5))
    b, _ = vb._plant_for_run(p, np.random.default_rng(5))
    assert s1 and a == b and a != vb.nominal_plant(p)
    assert vb._plant_for_run(params(**{"uncertainty.mode": "nominal"}),
                             np.random.default_rng(5))[0] == vb.nominal_plant(p)


# --- rehearsals ---------------------------------------------------------------
def test_preset_is_registered_with_its_contract():
    pre = get_preset("vrths-benchmark")
    assert pre.partition == "displacement" and pre.actuators == ("actuator",)
    assert pre.default_compensator in pre.compensators
    assert pre.default_pga_g == pytest.approx(0.4 * 0.34, abs=1e-3)
    assert vb.loop_steps(params())[0] == pytest.approx(1 / 4096)


def test_ideal_loading_reproduces_the_reference_to_integration_error():
    e = {}
    for rate in (1024, 4096):
        r = rehearse("vrths-benchmark", ideal=True, duration=6, overrides={"loop.rate_hz": rate})
        assert r.status == "completed"
        e[rate] = r.report["benchmark"]["J4"]
        assert r.report["benchmark"]["J1"] == 0 and r.report["benchmark"]["J2"] == 0
    assert e[4096] < 0.01                   # %
    assert 8 < e[1024] / e[4096] < 24       # second order in Δt


def test_zero_pure_delay_with_exact_sensors_is_the_ideal_loading():
    ideal = rehearse("vrths-benchmark", ideal=True, duration=3)
    pure = rehearse("vrths-benchmark", duration=3, compensator="none",
                    overrides={"actuator.model": "pure-delay", "sensors.lvdt_noise": 0,
                               "sensors.force_noise": 0})
    np.testing.assert_allclose(pure.record["hybrid.floor3.disp"], ideal.record["hybrid.floor3.disp"],
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_four_cases_with_the_default_compensator_meet_the_targets(case):
    r = rehearse("vrths-benchmark", overrides={"case": case})
    assert r.status == "completed", r.abort_reason
    j = r.report["benchmark"]
    assert abs(j["J1"]) <= 1.0 and j["J2"] <= 5.0 and j["J4"] <= 5.0, j
    assert set(j) == {f"J{i}" for i in range(1, 10)}
    assert r.report["tracking"]["actuator"]["delay_ms"] == pytest.approx(j["J1"], abs=1e-3)
    assert r.report["limits"]["actuator"]["force"][1] == pytest.approx(8900.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_perturbed_plants_with_the_default_compensator(seed):
    r = rehearse("vrths-benchmark", seed=seed)
    assert r.report["plant"]["sampled"] is True
    assert r.report["plant"]["k_e"] != KE
    j = r.report["benchmark"]
    assert r.status == "completed" and abs(j["J1"]) <= 1.0 and j["J2"] <= 5.0 and j["J4"] <= 5.0, j


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 4, 5])
def test_more_perturbed_plants_with_the_default_compensator(seed):
    test_perturbed_plants_with_the_default_compensator(seed)


def test_uncompensated_benchmark_is_stopped_by_the_instability_interlock():
    r = rehearse("vrths-benchmark", compensator="none")
    assert r.status == "aborted"
    reason = r.abort_reason
    assert reason.startswith("instability") and "critical delay" in reason and "at t=" in reason
    t_stop = float(reason.rsplit("t=", 1)[1].rstrip(" s"))
    assert t_stop < 3.0
    # stopped before any capacity: force, stroke and velocity all well inside
    lim = r.report["limits"]["actuator"]
    for k in ("force", "stroke", "velocity"):
        assert lim[k][0] < 0.8 * lim[k][1], (k, lim[k])
    assert np.isfinite(r.record["actuator.measured"]).all()


def test_without_the_interlock_the_uncompensated_test_grows_to_a_capacity_limit():
    r = rehearse("vrths-benchmark", compensator="none", overrides={"interlock.energy_ratio": 0})
    assert r.status == "aborted" and "limit" in r.abort_reason


def test_compensated_test_never_trips_the_instability_interlock_on_noise_alone():
    # seeded: sensor noise alone feeds a random-walk "energy" of ±0.01 J (seeds 0–5: −0.010…+0.007)
    r = rehearse("vrths-benchmark", pga_g=1e-5, duration=8, seed=5,
                 overrides={"uncertainty.mode": "nominal"})
    assert r.status == "completed"
    assert r.record["interface.spurious_energy"][-1] < 0.1 * 0.1


def test_cli_exit_status_3_on_instability(tmp_path, capsys):
    from vlab.cli import main
    code = main(["rehearse", "vrths-benchmark", "--compensator", "none", "--duration", "4",
                 "--out", str(tmp_path)])
    assert code == 3
    import json
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["status"] == "aborted" and rep["abort_reason"].startswith("instability")
    assert set(rep["benchmark"]) >= {"J1", "J9"}


def _undocumented(module):
    """Public names of ``module.__all__`` (and their public methods) with an undocumented
    parameter (numpydoc ``name : type`` lines), as tests/test_docstrings.py checks vlab's."""
    import inspect
    import re
    missing = []
    for name in module.__all__:
        obj = getattr(module, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue
        items = [(name, obj)]
        if inspect.isclass(obj):
            items += [(f"{name}.{m}", f) for m, f in vars(obj).items()
                      if not m.startswith("_") and inspect.isfunction(f)]
        for qual, o in items:
            doc = inspect.getdoc(o) or ""
            if not doc:
                missing.append(f"{qual}: no docstring")
                continue
            target = o.__init__ if inspect.isclass(o) else o
            for p in inspect.signature(target).parameters.values():
                if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                    continue
                if not re.search(rf"^\s*{re.escape(p.name)}\b[^\n]*:", doc, re.M) and \
                        not re.search(rf"^\s*(\w+, )*{re.escape(p.name)}(, \w+)* :", doc, re.M):
                    missing.append(f"{qual}: {p.name}")
    return missing


def test_public_names_are_documented():
    from vlab.hybrid import benchmark_partition
    assert _undocumented(vb) == [] and _undocumented(benchmark_partition) == []


@pytest.mark.slow
def test_an_init_lab_copy_rehearses_as_the_preset_to_the_pinned_fixtures(tmp_path):
    """``vlab init-lab --from vrths-benchmark`` + rehearse: the preset's report fixtures, 1e-9."""
    import reports_baseline as rb
    from test_reports_unchanged import FIXTURE, PINNED, _compare_case
    from vlab.labfile import init_lab
    lab = str(init_lab("vrths-benchmark", tmp_path / "copy")[0])
    _compare_case("copy --ideal", FIXTURE["cases"]["vrths-benchmark --ideal"],
                  rb.run_case(lab, True))
    _compare_case("copy", PINNED["cases"]["vrths-benchmark"], rb.run_pinned([lab])[lab])
