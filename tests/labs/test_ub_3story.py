"""ub-3story (its lab file of the shake-table kind + UbAnalysis) against closed forms, the
exact whole structure and the seed's comparison."""

import math

import mujoco
import numpy as np
import pytest

from vlab.controllers.base import PlantModel
from vlab.controllers.cross_compensation import CrossCompensation, prediction_weights
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import damped_modes, modal_analysis
from vlab.hybrid.unified import SEED_CASES
from vlab.labs import get_preset
from vlab.labs import ub_3story as ub
from vlab.labs.shake_table import unified
from vlab.labs.shake_table.specimen import actuator_specs
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

#: stated bound of the realistic loading system (series-spring control, no compensator,
#: default motion at 0.1 g, 20 s): RMS error of every floor's displacement and acceleration, %
REALISTIC_BOUND_PCT = 20.0
SHORT_FRF = "synthetic:white-noise?duration=30&f_low=0.3&f_high=20&rms_g=0.03&seed=7"


UB = get_preset("ub-3story")
LAB = UB.kind


def params(overrides=None) -> ParamSet:
    return ParamSet(UB.params, overrides)


def case_overrides(case, **extra):
    s = SEED_CASES[case]
    return {"partition.alpha_m": s.alpha_m, "partition.alpha_l": s.alpha_l,
            "partition.alpha_p": s.alpha_p, **extra}


def test_whole_structure_modes_closed_form():
    # uniform 3-storey shear building: ω_j = 2√(k/m) sin((2j−1)π/14); storey dashpots are
    # stiffness-proportional (C = (c/k) K), so ζ_j = (c/k) ω_j / 2
    p = params()
    s = LAB.whole_structure(p)
    f, z = damped_modes(s.M, s.C, s.K)
    for j in range(3):
        w = 2 * math.sqrt(5e4 / 50) * math.sin((2 * j + 1) * math.pi / 14)
        assert f[j] == pytest.approx(w / (2 * math.pi), rel=1e-9)      # |λ|/2π
        assert z[j] == pytest.approx(350 / 5e4 * w / 2, rel=1e-9)
    assert [round(v, 2) for v in f] == [2.24, 6.28, 9.07]


def test_whole_structure_frf_against_a_steady_state_simulation():
    # H(ω) = ι + ω² (K − ω²M + jωC)⁻¹ M ι: amplitude of the steady response to a sine
    p = params()
    dt = 1e-3
    for f in (1.7, 6.0):
        t = dt * np.arange(int(30 / dt))
        _, _, a = simulate_linear(LAB.whole_structure(p), np.sin(2 * np.pi * f * t), dt)
        tail = slice(len(t) - int(round(5 / f / dt)), len(t))
        h = ub.whole_structure_frf(p, [f])[0]
        for i in range(3):
            assert np.max(np.abs(a[tail, i])) == pytest.approx(abs(h[i]), rel=2e-3)


@pytest.mark.parametrize("case", sorted(SEED_CASES))
def test_ideal_loading_reproduces_the_reference_within_one_percent(case):
    r = rehearse("ub-3story", ideal=True, seed=3, duration=10, overrides=case_overrides(case))
    assert r.status == "completed"
    for name, acc in r.accuracy.items():
        assert acc["rms_error_pct"] < 1.0, name
    assert r.report["unified"]["physical_mass_kg"] == pytest.approx(
        (1 - SEED_CASES[case].alpha_m) * 50.0)


@pytest.mark.parametrize("case", sorted(SEED_CASES))
def test_realistic_loading_within_the_stated_bound(case):
    r = rehearse("ub-3story", seed=3, overrides=case_overrides(case))
    assert r.status == "completed"
    for name, acc in r.accuracy.items():
        assert acc["rms_error_pct"] < REALISTIC_BOUND_PCT, name
    for ch, lim in r.report["limits"].items():
        for what, (peak, cap) in lim.items():
            assert peak < cap, (ch, what)
    dem = r.report["demands"]
    if SEED_CASES[case].alpha_l == SEED_CASES[case].alpha_p == 0:
        assert dem["table"]["peak_stroke_m"] < 1e-4          # effective-force: table at rest
    if case == 3:
        # the table carries every load: the actuator's target is zero, so its tracking error
        # (relative to a zero reference) says nothing. What the case shows is that the actuator
        # holds zero force while the storey it pushes on works: its measured force stays a
        # small share of the specimen's storey shear (measured 4 %; 10 % allows for the
        # series-spring loop's residual velocity feedback and the load cell's noise)
        rec = r.record
        assert not np.any(rec["actuator.target"]) and not np.any(rec["unified.actuator_force"])
        held = np.sqrt(np.mean(rec["actuator.measured"] ** 2))
        shear = np.sqrt(np.mean(rec["interface.shear"] ** 2))
        assert 0 < held < 0.10 * shear


def test_seed_comparison_ideal_frequency_responses():
    figs, res = ub.seed_comparison(ideal=True, motion=SHORT_FRF, nperseg=8192)
    whole = figs["whole (simulated)"]
    assert [round(f, 1) for f, _ in figs["whole"]["peaks"]][:1] == [2.2]
    for case in SEED_CASES:
        v = figs[f"case {case}"]
        assert v["rms_error_pct"] < 1.0                      # against the same estimator
        assert len(v["peaks"]) == len(whole["peaks"]) == 3
        assert v["coherence_min"] > 0.5


def test_plot_frequency_responses_writes_a_png(tmp_path):
    p = params()
    r = rehearse("ub-3story", ideal=True, motion=SHORT_FRF, duration=10, seed=1)
    figs = ub.frequency_response_figures({"case 2": r}, p, 3, nperseg=4096)
    out = tmp_path / "frf.png"
    ub.plot_frequency_responses(figs, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_natural_velocity_feedback_closed_form():
    # a force loop on a moving specimen acts as Z(jω) = −f/ẋ_p (EffectiveForceControl);
    # κ = 0: the mid-band dashpot k_h/ω_f plus the integral's mass; κ = 1 cancels it
    p = params({"actuator.control": "force"})
    meas = ub.velocity_feedback_test(LAB, p, 1.0, 0.005)
    z = unified.inner_controller(LAB, p).velocity_impedance(1.0)
    # measured 4.4 % and 1.1 % off at 1 Hz: the closed form is the continuous linearised loop,
    # the loop runs sampled (hold and a step's delay: 0.4 % at 0.5 Hz, 7 % at 2 Hz)
    assert meas["damping_n_s_m"] == pytest.approx(z.real, rel=0.10)
    assert meas["mass_kg"] == pytest.approx(z.imag / (2 * math.pi), rel=0.03)
    assert unified.inner_controller(LAB, p).natural_velocity_damping == pytest.approx(
        actuator_specs(LAB.cfg, p)[1].oil_stiffness_n_m / (2 * math.pi * 30.0))
    eff = ub.velocity_feedback_test(LAB, params({"actuator.control": "effective-force"}),
                                    1.0, 0.005)
    assert abs(complex(eff["damping_n_s_m"], 2 * math.pi * eff["mass_kg"])) < 0.05 * abs(z)
    assert eff["peak_force_n"] < 0.05 * meas["peak_force_n"]


def test_series_spring_is_forgiving_of_the_specimens_motion():
    force = ub.velocity_feedback_test(LAB, params({"actuator.control": "force"}), 2.0)
    series = ub.velocity_feedback_test(LAB, params(), 2.0)
    assert series["peak_force_n"] < 0.02 * force["peak_force_n"]


@pytest.mark.parametrize("control", ["effective-force", "series-spring"])
def test_identified_loop_delays_match_their_models(control):
    p = params({"actuator.control": control})
    ident = ub.identify_channels(LAB, p)
    model_t, model_a = ub.model_delays(LAB, p)
    assert ident["actuator"]["delay_s"] == pytest.approx(model_a, abs=5e-4)
    assert ident["table"]["delay_s"] == pytest.approx(model_t, abs=5e-4)
    assert ident["table"]["gain"] == pytest.approx(1.0, abs=0.03)
    # without explicit feed-forward the table lags (1 − kp g_v Δt)/(kp g_v) = 7 ms (the P
    # term's one-step lead kp g_v Δt = 0.125 of the velocity is all that is fed forward)
    q = params({"table.velocity_feedforward": 0.0, "table.valve_lead": False})
    w = 1500 * 1e-3 / (1.2e-3 * 10)
    assert ub.model_delays(LAB, q)[0] == pytest.approx((1 - w * 1e-3) / w, rel=0.05)


def test_physical_half_compiles_and_exports():
    for ideal in (False, True):
        spec = unified.ideal_spec(LAB, params()) if ideal else LAB.build_physical(params())
        model = spec.compile()
        again = mujoco.MjModel.from_xml_string(spec.to_xml())
        assert again.nq == model.nq == (1 if ideal else 3)
    p = params(case_overrides(1))
    m = LAB.build_physical(p).compile()
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "floor2")
    assert m.body_mass[body] == pytest.approx(0.23 * 50.0)          # the reduced-mass specimen
    assert LAB.whole_structure(p).M[1, 1] == pytest.approx(50.0, rel=1e-12)   # the whole floor
    # force loops push through the stiff load cell, series-spring control the file's spring
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "load_cell")
    assert m.jnt_stiffness[j] == 2e4
    m = LAB.build_physical(params({"actuator.control": "effective-force"})).compile()
    assert m.jnt_stiffness[j] == 5e7


def test_storey_shear_sensor_reads_the_restoring_force():
    p = params()
    spec = unified.ideal_spec(LAB, p)
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[0], d.qvel[0] = 0.002, 0.05
    mujoco.mj_forward(m, d)
    adr = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "storey2_shear")]
    assert -d.sensordata[adr] == pytest.approx(5e4 * 0.002 + 350 * 0.05)


def test_condensed_top_model_against_the_full_low_modes_and_in_the_loop(tmp_path):
    from ub_variants import lab_with_top
    from vlab.labs import get_preset as load
    from vlab.labs.ub_3story.planning import _Rigs
    path = lab_with_top(tmp_path, 6)
    six = load(path)
    ov = {"partition.alpha_m": 0.0, "partition.alpha_l": 1.0, "partition.alpha_p": 0.0}
    full = _Rigs(six.kind).top_model(ParamSet(six.params, ov))
    f_full, _ = modal_analysis(full.full.M, full.full.K)
    errs = {}
    for kind, n in (("modal", 3), ("guyan", 4)):
        q = {**ov, "partition.top_model": kind, "partition.top_reduced_dofs": n}
        top = _Rigs(six.kind).top_model(ParamSet(six.params, q))
        f_red, _ = modal_analysis(top.structure.M, top.structure.K)
        assert f_red[0] == pytest.approx(f_full[0], rel=5e-3 if kind == "guyan" else 1e-9)
        r = rehearse(path, ideal=True, seed=3, duration=8, overrides=q)
        errs[kind] = r.accuracy["floor3.disp"]["rms_error_pct"]
        assert r.report["unified"]["top_missing_mass_kg"] == pytest.approx(top.missing_mass, abs=1e-3)
    assert errs["modal"] < 0.5 and errs["guyan"] < 10.0


def test_interlock_stops_the_table():
    r = rehearse("ub-3story", seed=1, duration=10, overrides=case_overrides(3, **{"table.stroke": 0.01}))
    assert r.status == "aborted"
    assert "actuator 'table' stroke limit 0.01 m exceeded at t=" in r.abort_reason
    assert 0 < r.record.n < 10000


def test_prediction_weights_and_cross_compensation():
    w = prediction_weights(2, 8, 3.5)
    nodes = -np.arange(8.0)
    for poly in ([1.0], [0.3, -2.0], [0.1, 0.4, -0.7]):
        assert w @ np.polyval(poly, nodes) == pytest.approx(np.polyval(poly, 3.5), abs=1e-10)
    # lead: a sine delayed by τ_A is restored; align: the faster channel is delayed
    dt, tau_a, tau_t = 1e-3, 0.004, 0.001
    cc = CrossCompensation("lead", order=2, window=12)
    cc.table_delay_s = tau_t
    cc.reset(PlantModel(dt=dt, delay_s=tau_a))
    t = dt * np.arange(2000)
    x = np.sin(2 * np.pi * 2 * t)
    led = np.array([cc.step(ti, xi, 0.0) for ti, xi in zip(t, x)])
    ahead = np.sin(2 * np.pi * 2 * (t + tau_a))
    assert np.max(np.abs(led[100:] - ahead[100:])) < 1e-3
    assert cc.table_lead_s == tau_t
    al = CrossCompensation("align")
    al.table_delay_s = tau_t
    al.reset(PlantModel(dt=dt, delay_s=tau_a))
    tab = np.array([al.table_step(xi) for xi in x])
    act = np.array([al.step(0.0, xi, 0.0) for xi in x])
    np.testing.assert_allclose(tab[100:], np.sin(2 * np.pi * 2 * (t[100:] - (tau_a - tau_t))),
                               atol=2e-4)
    np.testing.assert_allclose(act, x)


@pytest.mark.slow
def test_seed_comparison_realistic_frequency_responses(tmp_path):
    figs, res = ub.seed_comparison(ideal=False, png=tmp_path / "frf.png")
    for case in SEED_CASES:
        assert res[f"case {case}"].status == "completed"
        assert figs[f"case {case}"]["rms_error_pct"] < 15.0
    assert (tmp_path / "frf.png").exists()


@pytest.mark.slow
@pytest.mark.parametrize("comp", ["smith", "cross", "polynomial"])
def test_compensators_run_every_case(comp):
    for case in (2, 3, 4, 5):
        r = rehearse("ub-3story", seed=3, compensator=comp, overrides=case_overrides(case))
        assert r.status == "completed"
        assert max(a["rms_error_pct"] for a in r.accuracy.values()) < 25.0
