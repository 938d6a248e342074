"""berkeley-insulator against closed forms, the exact linear model and the seed's figures."""

import math

import mujoco
import numpy as np
import pytest

from vlab import metrics
from vlab.errors import InputError
from vlab.labs import berkeley_insulator as bk
from vlab.motion import load_motion
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

G = 9.80665
MOTION = "synthetic:ieee693?level=high&damping=0.02&f_min=1&seed=1"


@pytest.fixture(scope="module")
def p():
    return ParamSet(bk.PARAMS)


@pytest.fixture(scope="module")
def motion():
    return load_motion(MOTION).scaled_to_pga(0.5)


# ------------------------------------------------------------------ models against closed forms
def test_support_is_the_seeds_sdof(p):
    # seed: k = 9.63 kN/mm, m = 2.63 t, T = 0.104 s, ζ = 1 %
    s = bk.support_structure(p)
    m, c, k = s.M[0, 0], s.C[0, 0], s.K[0, 0]
    assert m == 2630.0
    assert k == pytest.approx(9.63e6, rel=1e-4)
    assert 2 * math.pi * math.sqrt(m / k) == pytest.approx(0.104, abs=5e-4)
    assert c / (2 * math.sqrt(k * m)) == pytest.approx(0.01, rel=1e-12)


@pytest.mark.parametrize("n, tol", [(5, 0.025), (12, 0.005)])
def test_porcelain_chain_converges_to_the_euler_bernoulli_cantilever(n, tol):
    # rigid flange, no end masses, no gravity: f1 = 1.8751²/(2π)·√(EI/(m̄L⁴))
    d = bk.design_insulator(2.29, 150.0, 0.0, 1e-3, n, 0.14, 1e11, None, 0.0, gravity=False)
    ei = 1e11 * math.pi * 0.14 ** 4 / 64
    f_eb = 1.8751 ** 2 / (2 * math.pi) * math.sqrt(ei / (150 / 2.29 * 2.29 ** 4))
    assert d.frequency_hz == pytest.approx(f_eb, rel=tol)


def test_flange_is_tuned_to_the_seeds_insulator_frequency(p):
    d = bk.insulator_design(p)
    assert d.frequency_hz == pytest.approx(5.13, rel=1e-9)
    assert d.damping_ratio == pytest.approx(0.02, rel=1e-6)
    assert d.rod_frequency_hz > 2 * d.frequency_hz      # the base connection makes it 5 Hz
    with pytest.raises(InputError, match="porcelain chain alone"):
        bk.insulator_design(ParamSet(bk.PARAMS, {"insulator.frequency_hz": 40.0}))


def test_free_vibration_of_the_mujoco_insulator(p):
    # identified from a time-domain MuJoCo run, not from the design's eigenvalues
    f, zeta, _x = bk.free_vibration(p)
    assert f == pytest.approx(5.13, rel=0.01)      # seed: 5.13 Hz (RTHS); 5 % asked
    assert zeta == pytest.approx(0.02, rel=0.05)


def test_strain_gauges_and_load_cell_under_a_static_tip_load(p):
    # Static cantilever: P at the top → base moment P·h, ε = ±P·h·c/(EI); the load
    # cell carries −P (the table holds the insulator back). Inverse dynamics at rest.
    d = bk.insulator_design(p)
    model = bk.build_physical(p, ideal=True).compile()
    model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"insulator_seg{d.n_segments}")
    P = 1000.0
    data.xfrc_applied[top, 0] = P
    mujoco.mj_forward(model, data)   # places the frames
    data.xfrc_applied[top, 0] = P
    data.qacc[:] = 0.0
    mujoco.mj_inverse(model, data)
    com_z = data.xipos[top, 2]        # xfrc acts at the body's centre of mass
    gauge_z = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "base_gauge"), 2]
    chans = {s.name: s for s in bk.sensors(p, ideal=True)}

    def read(name):
        s = chans[name]
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s.mujoco_sensor)
        return data.sensordata[model.sensor_adr[sid] + s.component] * s.scale

    eps = P * (com_z - gauge_z) * 0.07 / (1e11 * math.pi * 0.14 ** 4 / 64)
    assert read("insulator.strain_a") == pytest.approx(eps, rel=1e-6)   # −x face: tension
    assert read("insulator.strain_b") == pytest.approx(-eps, rel=1e-6)
    assert read("insulator.load_cell") == pytest.approx(-P, rel=1e-9)


def test_load_cell_includes_the_insulators_inertia(p):
    # rigid-body acceleration a of the base: the load cell reads (total mass)·a
    model = bk.build_physical(p, ideal=True).compile()
    data = mujoco.MjData(model)
    model.opt.gravity[0] = -1.0             # table frame accelerating at +1 m/s²
    data.qacc[:] = 0.0
    mujoco.mj_inverse(model, data)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "load_cell")
    assert data.sensordata[model.sensor_adr[sid]] == pytest.approx(
        bk.insulator_design(p).total_mass, rel=1e-9)


def test_whole_model_modes_against_a_two_dof_closed_form(p):
    # The insulator's first fixed-base mode as an SDOF (its effective modal mass), the rest of
    # its mass rigid on the support: the 2-DOF closed form predicts the coupled modes.
    d = bk.insulator_design(p)
    M, Kg = bk._chain_matrices(d)
    K = Kg + np.diag([d.base_stiffness] + [d.hinge_stiffness] * (d.n_segments - 1))
    import scipy.linalg
    lam, phi = scipy.linalg.eigh(K, M)
    # influence of a base translation on the hinge coordinates: the chain's mass coupling
    model = bk.build_conventional(p).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    Mf = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, Mf)
    L = phi[:, 0] @ Mf[1:, 0]                  # participation of mode 1 in a base translation
    m1 = L ** 2 / (phi[:, 0] @ M @ phi[:, 0])
    w1 = math.sqrt(lam[0])
    m_s = 2630.0 + d.total_mass - m1
    k_s = bk.support_structure(p).K[0, 0]
    # [[m_s + m1, m1], [m1, m1]] ẍ + diag(k_s, m1 w1²) x = 0 (x: support, insulator relative)
    M2 = np.array([[m_s + m1, m1], [m1, m1]])
    K2 = np.diag([k_s, m1 * w1 ** 2])
    f2 = np.sqrt(scipy.linalg.eigh(K2, M2, eigvals_only=True)) / (2 * math.pi)
    f_full, _z = bk.coupled_frequencies(p)
    assert f_full[:2] == pytest.approx(f2, rel=0.005)
    assert f_full[0] < 5.13 and f_full[1] < 9.63        # each lowered by the other's mass


def test_conventional_test_matches_the_exact_linear_model(p, motion):
    m = motion.truncated(8.0)
    cst = bk.conventional_test(p, m)
    lin = bk.linear_reference(p, m)
    for name in bk.OUTPUTS:
        assert metrics.rms_error_pct(cst[name], lin[name]) < 0.2, name


# ------------------------------------------------------------------ the hybrid test
def test_ideal_loading_reproduces_the_linear_reference():
    r = rehearse("berkeley-insulator", ideal=True, duration=8, seed=1)
    assert r.status == "completed"
    for name, acc in r.report["accuracy_vs_target_motion"].items():
        assert acc["rms_error_pct"] < 1.0, name
        assert acc["peak_error_pct"] < 0.5, name
    assert r.report["insulator_frequency_hz"]["rths"] == pytest.approx(5.13, rel=0.01)


def test_ideal_error_is_second_order_in_the_loop_step():
    e = [rehearse("berkeley-insulator", ideal=True, duration=5, overrides={"loop.rate_hz": rate})
         .report["accuracy_vs_target_motion"]["support.disp"]["rms_error_pct"]
         for rate in (1000, 2000)]
    assert 3.0 < e[0] / e[1] < 5.0


def test_displacement_partition_sign_and_target():
    # the table target is the support top's absolute displacement, the measured force enters
    # with a + sign: a constant force F on a static support gives u = F/k
    from vlab.hybrid.displacement_partition import DisplacementPartition
    from vlab.hybrid.integrators import make_integrator
    from vlab.hybrid.structure import LinearStructure
    k, m, dt = 1e6, 1000.0, 1e-3
    s = LinearStructure([[m]], [[2 * 0.5 * math.sqrt(k * m)]], [[k]], dof_names=("support",))
    part = DisplacementPartition(s, make_integrator("central-difference", s.M, s.C, s.K, dt),
                                 np.zeros(3001), dt, "support")
    targets, f = np.zeros(1), np.array([500.0])
    for n in range(3000):
        part.propose(n, targets)
        part.commit(n, f)
    assert part.integrator.x[0] == pytest.approx(500.0 / k, rel=1e-6)
    assert targets[0] == pytest.approx(500.0 / k, rel=1e-4)


def test_feedforward_error_is_identified_on_the_bare_table(p):
    comp = bk.TableFeedforwardError()
    plant = bk.table_plant_model(p, with_model=False)
    comp.reset(plant)
    slope = comp.table_e[-1] / comp.table_v[-1]
    # the bare table under P control lags by about 1/(kp·K_q) ≈ 11 ms (first-order loop)
    k_q = 0.889 / 10.0
    assert slope == pytest.approx(1.0 / (1000.0 * k_q), rel=0.15)


@pytest.fixture(scope="module")
def realistic():
    """The seed's set-up (displacement control + feed-forward error) and TVC, 12 s."""
    disp = rehearse("berkeley-insulator", duration=12, seed=1)
    none = rehearse("berkeley-insulator", duration=12, seed=1, compensator="none")
    tvc = rehearse("berkeley-insulator", duration=12, seed=1, compensator="none",
                   overrides={"table.control": "tvc"})
    return disp, none, tvc


def test_rths_against_the_virtual_conventional_test(realistic):
    r = realistic[0]
    assert r.status == "completed"
    rep = r.report
    # the insulator's frequency, identified from each test's records, within 5 %
    f = rep["insulator_frequency_hz"]
    assert abs(f["difference_pct"]) < 5.0
    assert f["rths"] == pytest.approx(5.13, rel=0.05)
    # top-of-support acceleration and peak base strain within 10 %
    assert rep["accuracy"]["support.abs_acc"]["rms_error_pct"] < 10.0
    assert abs(rep["base_strain"]["difference_pct"]) < 10.0
    assert rep["limits"]["table"]["stroke"][0] < 0.127


def test_feedforward_error_compensation_removes_the_table_lag(realistic):
    disp, none, _ = realistic
    d_none = none.report["tracking"]["table"]["delay_ms"]
    d_comp = disp.report["tracking"]["table"]["delay_ms"]
    assert d_none > 8.0                 # P-controlled table: ≈ 11 ms
    assert abs(d_comp) < 2.0
    assert disp.accuracy["support.abs_acc"]["rms_error_pct"] < \
        none.accuracy["support.abs_acc"]["rms_error_pct"]


def test_tvc_reproduces_short_period_spectral_acceleration(realistic):
    disp, _, tvc = realistic
    e_disp = disp.report["table_spectrum"]["short_period_error_pct"]
    e_tvc = tvc.report["table_spectrum"]["short_period_error_pct"]
    assert e_disp > 15.0                # seed, Fig. 8: displacement tracking ≠ acceleration
    assert e_tvc < 0.5 * e_disp
    assert e_tvc < 10.0
    assert tvc.accuracy["insulator.base_strain"]["rms_error_pct"] < \
        disp.accuracy["insulator.base_strain"]["rms_error_pct"]


def test_ideal_rejects_a_support_lighter_than_three_insulators():
    with pytest.raises(InputError, match="of the mass of the substructure DOF under it"):
        rehearse("berkeley-insulator", ideal=True, duration=1,
                 overrides={"support.mass": 400.0})


def test_interlock_stops_a_too_short_stroke():
    r = rehearse("berkeley-insulator", duration=6, seed=1, compensator="none",
                 overrides={"table.stroke": 0.01})
    assert r.status == "aborted"
    assert "actuator 'table' stroke limit 0.01 m exceeded" in r.abort_reason
    assert np.isfinite(r.record["hybrid.insulator.base_strain"]).all()


# ------------------------------------------------------------------ seed 003, Fig. 7 (physics)
def test_parametric_trends_of_the_whole_model(motion):
    """Peak base strain against f_ss/f_ins on the exact linear model (seed 003, Fig. 7)."""
    acc = motion.scaled_to_pga(0.2).resampled(1e-3).acc
    fs = np.geomspace(1.9, 10.0, 12)
    peaks = {}
    for z in (0.01, 0.03, 0.05):
        peaks[z] = np.array([np.max(np.abs(bk.linear_reference(ParamSet(bk.PARAMS, {
            "support.frequency_hz": f, "support.damping_ratio": z}), acc)["insulator.base_strain"]))
            for f in fs])
    ratio = fs / 5.13
    for z, e in peaks.items():
        assert 0.9 <= ratio[np.argmax(e)] <= 1.3, z      # seed: ≈ 1.2
        assert e.max() > 1.4 * e[-1] and e.max() > 1.4 * e[0]
    spread = peaks[0.01] - peaks[0.05]                  # what 1 % → 5 % damping changes, -
    band = (ratio >= 0.8) & (ratio <= 1.25)
    assert spread[band].max() == spread.max()            # most near tuning (seed: 0.8–1.2)
    assert spread[band].max() > 0.4 * peaks[0.03][band].max()
    assert abs(spread[fs > 9]).max() < 0.05 * peaks[0.03][fs > 9].min()   # none if f_ss > 9 Hz
