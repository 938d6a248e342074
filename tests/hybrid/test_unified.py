"""The unified formulation (seed 000) against closed forms and the exact whole structure.

The physical storey of the loop tests here is not MuJoCo but the exact
solution of ``m^p ẍ + c ẋ + k x = f_a − m^p ü_T`` with the loads linear between
the targets (first-order hold, matrix exponential): what an ideal loading
system does, so that only the partition's own approximations remain.
"""

import math

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.partition import ForceBasedPartition
from vlab.hybrid.reference import foh_propagators, simulate_linear
from vlab.hybrid.structure import modal_analysis, shear_building
from vlab.hybrid.unified import (SEED_CASES, LoadSplit, UnifiedPartition, closed_loop_matrices,
                                 partition_shear_building, reduce_top)
from vlab.loading.table import displacement_reference
from vlab.metrics import rms_error_pct
from vlab.record import Record

M, K, C = 50.0, 5.0e4, 350.0          # ub-3story's storeys


def three_storey(n=3):
    return partition_shear_building([M] * n, [K] * n, [C] * n, 2)


def eigs(Mq, Cq, Kq):
    n = Mq.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(Mq, Kq), -np.linalg.solve(Mq, Cq)]])
    return np.sort_complex(np.linalg.eigvals(A))


def ground_motion(duration=8.0, dt=1e-3, seed=0):
    """Band-limited random ground acceleration (0.3–12 Hz), m/s², drift-free, with u_g."""
    from scipy import signal
    n = int(round(duration / dt)) + 1
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, [0.3, 12.0], btype="bandpass", fs=1 / dt, output="sos")
    a = signal.sosfiltfilt(sos, rng.standard_normal(n))
    a *= 1.0 / np.std(a) * np.hanning(n) ** 0.2
    u, _, acc = displacement_reference(a, dt, 0.1)
    return u, acc


def ideal_loop(parts, split, dt=1e-3, duration=8.0, integrator="central-difference",
               built_mass=None, **kw):
    """Run UnifiedPartition against an exact physical storey; return (record, reference)."""
    u_g, a_g = ground_motion(duration, dt)
    top = reduce_top(parts.top) if "top" not in kw else kw.pop("top")
    st = top.structure
    ti = make_integrator(integrator, st.M, st.C, st.K, dt)
    bi = make_integrator(integrator, parts.base.M, parts.base.C, parts.base.K, dt)
    part = UnifiedPartition(split, parts.mass, top, ti, a_g, base=parts.base, base_integrator=bi,
                            ground_disp=u_g, **kw)
    m_p = part.m_p if built_mass is None else built_mass
    k, c = parts.stiffness, parts.damping
    A = np.array([[0.0, 1.0], [-k / m_p, -c / m_p]])
    B = np.array([[0.0], [1.0 / m_p]])
    Phi, G0, G1 = foh_propagators(A, B, dt)
    n_steps = len(a_g) - 1
    rec = Record(part.columns(), n_steps)
    part.bind(rec)
    z = np.zeros(2)
    u_prev = 0.0
    targets = np.zeros(2)
    for n in range(n_steps):
        part.propose(n, targets)
        u = targets[1] - m_p * targets[0]
        z = Phi @ z + G0[:, 0] * u_prev + G1[:, 0] * u
        u_prev = u
        x, v = z
        rel_acc = (u - c * v - k * x) / m_p
        part.commit(n, np.array([rel_acc + targets[0], k * x + c * v, x]))
        part.record(n, rec.data[n])
        if not np.isfinite(z).all() or abs(x) > 1e3:
            rec.truncate(n + 1)
            break
    ref = simulate_linear(parts.whole, a_g, dt)
    return rec, ref


def hybrid_floors(rec, parts):
    """Floor displacements (relative to the ground) of a unified run, columns 1 … n."""
    d1 = rec["base.floor1.disp"]
    d2 = d1 + rec["interface.drift"]
    out = [d1, d2]
    for f in range(3, parts.whole.n_dof + 1):
        out.append(d2 + rec[f"top.floor{f}.rel_disp"])
    return np.column_stack(out)


def worst_error(rec, ref, parts):
    x = hybrid_floors(rec, parts)
    xr = ref[0][1:rec.n + 1]
    return max(rms_error_pct(x[:, i], xr[:, i]) for i in range(x.shape[1]))


# --- the load division ----------------------------------------------------------------------
def test_load_split_rejects_out_of_range_coefficients():
    with pytest.raises(InputError, match="alpha_m"):
        LoadSplit(1.0, 0.0, 0.0)
    with pytest.raises(InputError, match="alpha_l"):
        LoadSplit(0.0, 1.5, 0.0)
    with pytest.raises(InputError, match="alpha_p"):
        LoadSplit(0.0, 0.0, -0.1)


def test_seed_cases_and_their_test_types():
    assert [(s.alpha_m, s.alpha_l, s.alpha_p) for s in SEED_CASES.values()] == [
        (0.77, 0.0, 0.0), (0.0, 0.5, 0.5), (0.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    assert SEED_CASES[5].kind == "dynamic"
    assert SEED_CASES[4].kind == "effective-force"
    assert SEED_CASES[1].kind == "mass-split effective-force"
    assert SEED_CASES[3].kind == "quasi-dynamic"


@pytest.mark.parametrize("split", list(SEED_CASES.values()) + [LoadSplit(0.4, 0.3, 0.7)])
def test_table_and_actuator_loads_add_up_to_the_experimental_equation(split):
    # −m^p ü_T + f_a = −m^p ü1 − m^v ü2 + f_t for any (ü1, ü2, f_t): equation (*)
    rng = np.random.default_rng(1)
    m_p, m_v = split.masses(M)
    assert m_p + m_v == pytest.approx(M) and m_p == pytest.approx((1 - split.alpha_m) * M)
    for a1, a2, ft in rng.normal(size=(5, 3)) * [3.0, 4.0, 200.0]:
        ut = split.table_acceleration(a1, ft, m_p)
        fa = split.actuator_force(a1, a2, ft, m_p, m_v)
        assert -m_p * ut + fa == pytest.approx(-m_p * a1 - m_v * a2 + ft, rel=1e-12, abs=1e-9)
        # the shares: table α_l of the base load and α_p of the top force
        assert ut == pytest.approx(split.alpha_l * a1 - split.alpha_p * ft / m_p)


@pytest.mark.parametrize("split", list(SEED_CASES.values()) + [LoadSplit(0.5, 0.5, 0.5),
                                                               LoadSplit(0.3, 0.8, 0.2)])
def test_ideal_hybrid_system_has_the_whole_structures_eigenvalues(split):
    parts = three_storey()
    whole = eigs(parts.whole.M, parts.whole.C, parts.whole.K)
    Mq, Cq, Kq, b = closed_loop_matrices(parts, split)
    np.testing.assert_allclose(eigs(Mq, Cq, Kq), whole, rtol=1e-10, atol=1e-9)


def test_equivalent_acceleration_must_use_the_physical_mass():
    # the seed slide's m2 in place of m2^p: right for α_m = 0, wrong with α_m α_p ≠ 0
    parts = three_storey()
    whole = eigs(parts.whole.M, parts.whole.C, parts.whole.K)
    ok = closed_loop_matrices(parts, LoadSplit(0.0, 0.5, 0.5), equivalent_mass=parts.mass)
    np.testing.assert_allclose(eigs(*ok[:3]), whole, rtol=1e-10, atol=1e-9)
    bad = closed_loop_matrices(parts, LoadSplit(0.5, 0.5, 0.5), equivalent_mass=parts.mass)
    assert np.max(np.abs(eigs(*bad[:3]) - whole)) > 0.5          # rad/s


# --- the partition -------------------------------------------------------------------------
def test_partition_of_a_shear_building():
    m, k, c = [10.0, 20.0, 30.0, 40.0], [1e4, 2e4, 3e4, 4e4], [5.0, 6.0, 7.0, 8.0]
    parts = partition_shear_building(m, k, c, 2)
    assert (parts.mass, parts.stiffness, parts.damping, parts.n_base) == (20.0, 2e4, 6.0, 1)
    np.testing.assert_allclose(parts.base.K, [[1e4]])
    np.testing.assert_allclose(parts.top.K, shear_building(m[2:], k[2:], c[2:]).K)
    # interface forces of a whole-structure state: storey shears
    x = np.array([0.001, 0.003, 0.004, 0.0045])
    v = np.array([0.01, 0.02, 0.0, -0.01])
    f21, ft = parts.interface_forces(x, v)
    assert f21[0] == pytest.approx(2e4 * 0.002 + 6.0 * 0.01)
    assert ft[0] == pytest.approx(3e4 * 0.001 + 7.0 * -0.02)
    with pytest.raises(InputError, match="experimental_storey"):
        partition_shear_building(m, k, c, 4)


def test_special_case_gives_the_same_targets_as_force_based_partition():
    # jhu-4story: storey 1 physical on the ground, storeys 2–4 computed; α = (0, 1, 0)
    dt, n_steps = 1e-3, 600
    comp = shear_building([70.0] * 3, [5e4] * 3, [187.0] * 3)
    t = dt * np.arange(n_steps + 1)
    ag = 2.0 * np.sin(2 * np.pi * 1.3 * t) * np.minimum(1, t / 0.2)
    a_floor = 3.0 * np.sin(2 * np.pi * 1.3 * t - 0.4) + 0.5 * np.sin(2 * np.pi * 6 * t)
    for name in ("central-difference", "cr"):
        fb = ForceBasedPartition(comp, make_integrator(name, comp.M, comp.C, comp.K, dt),
                                 5e4, 187.0, ag)
        un = UnifiedPartition(LoadSplit(0.0, 1.0, 0.0), 70.0, comp,
                              make_integrator(name, comp.M, comp.C, comp.K, dt), ag,
                              top_coupling="acceleration")
        t_fb, t_un = np.zeros(2), np.zeros(2)
        for n in range(n_steps):
            fb.propose(n, t_fb)
            un.propose(n, t_un)
            assert t_un[0] == t_fb[0]                                  # the table: ü_g
            assert t_un[1] == pytest.approx(t_fb[1], rel=1e-12, abs=1e-12)  # the force: R_c,1
            fb.commit(n, np.array([a_floor[n + 1]]))
            un.commit(n, np.array([a_floor[n + 1], 123.0, 4e-3]))     # shear, drift unused here
        np.testing.assert_allclose(un.top_integrator.x, fb.integrator.x, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("case", sorted(SEED_CASES))
def test_ideal_loop_reproduces_the_whole_structure(case):
    parts = three_storey()
    rec, ref = ideal_loop(parts, SEED_CASES[case], history_window=6)
    assert worst_error(rec, ref, parts) < 0.2


def test_acceleration_coupling_also_reproduces_the_whole_structure():
    parts = three_storey()
    rec, ref = ideal_loop(parts, SEED_CASES[2], top_coupling="acceleration")
    assert worst_error(rec, ref, parts) < 0.5


def test_coupling_error_is_second_order_in_the_step():
    # central difference plus order-2 extrapolation: error ratio ≈ 4 per halving of Δt
    parts = three_storey()
    e = [worst_error(*ideal_loop(parts, SEED_CASES[4], dt=dt, duration=4.0), parts)
         for dt in (2e-3, 1e-3)]
    assert 3.0 < e[0] / e[1] < 5.5


def test_table_displacement_integrates_to_the_table_acceleration():
    # u_T = α_l u1 + (α_p/m^p)(ιᵀM_t x_t + m_t u2): its second difference is ü_T
    parts = three_storey()
    for case in (2, 3):
        rec, _ = ideal_loop(parts, SEED_CASES[case], duration=4.0)
        u = rec["unified.table_disp"]
        a = rec["unified.table_acc"][1:-1]
        a2 = (u[2:] - 2 * u[1:-1] + u[:-2]) / 1e-6
        assert rms_error_pct(a2[50:], a[50:]) < 1.0


def test_measured_virtual_inertia_is_unstable_beyond_half_the_mass():
    # m^p ẍ(t) + α_m m2 ẍ(t − Δt) + …: neutral, unstable iff α_m m2 > m^p, i.e. α_m > ½
    parts = three_storey()
    for am, stable in ((0.4, True), (0.6, False)):
        rec, ref = ideal_loop(parts, LoadSplit(am, 0.0, 0.0), duration=2.0,
                              virtual_inertia="measured")
        peak = np.max(np.abs(rec["interface.drift"]))
        assert (peak < 10 * np.max(np.abs(ref[0][:, 1] - ref[0][:, 0]))) == stable
    rec, ref = ideal_loop(parts, LoadSplit(0.77, 0.0, 0.0), duration=2.0)   # equilibrium
    assert worst_error(rec, ref, parts) < 0.3


def test_a_wrongly_built_mass_shows_in_the_result():
    parts = three_storey()
    rec, ref = ideal_loop(parts, SEED_CASES[1], duration=6.0, built_mass=1.1 * 0.23 * M)
    assert worst_error(rec, ref, parts) > 5.0


# --- condensed top models ------------------------------------------------------------------
def top_of(n_top=6):
    return partition_shear_building([M] * (n_top + 2), [K] * (n_top + 2), [C] * (n_top + 2), 2).top


def test_full_top_model_interface_vectors():
    top = reduce_top(top_of(3), "full")
    np.testing.assert_allclose(top.force_stiffness, [K, 0, 0])
    np.testing.assert_allclose(top.force_damping, [C, 0, 0])
    assert top.missing_mass == 0.0 and top.carried_mass == pytest.approx(3 * M)


def test_guyan_top_model_against_the_full_models_low_modes():
    top = top_of(6)
    f_full, _ = modal_analysis(top.M, top.K)
    for n_keep, tol in ((3, 0.02), (4, 0.005)):
        red = reduce_top(top, "guyan", n_keep)
        f_red, _ = modal_analysis(red.structure.M, red.structure.K)
        assert np.all(f_red >= f_full[:n_keep] * (1 - 1e-12))   # Rayleigh–Ritz upper bounds
        assert f_red[0] == pytest.approx(f_full[0], rel=tol)
        assert red.missing_mass == 0.0                           # ι is in the span of T
        np.testing.assert_allclose(red.T[0], np.eye(n_keep)[0])  # the interface floor is a master
        # interface force of the reduced model = that of the full one for x = T q
        q = np.random.default_rng(2).normal(size=n_keep)
        assert red.force_stiffness @ q == pytest.approx(top.iota @ top.K @ (red.T @ q))


def test_modal_top_model_keeps_the_low_modes_and_its_missing_mass():
    top = top_of(6)
    f_full, phi = modal_analysis(top.M, top.K)
    red = reduce_top(top, "modal", 3)
    f_red, _ = modal_analysis(red.structure.M, red.structure.K)
    np.testing.assert_allclose(f_red, f_full[:3], rtol=1e-10)
    gamma = phi.T @ top.M @ top.iota                               # participation factors
    assert red.missing_mass == pytest.approx(6 * M - np.sum(gamma[:3] ** 2), rel=1e-9)
    assert red.missing_mass == pytest.approx(np.sum(gamma[3:] ** 2), rel=1e-9)


def test_condensed_top_in_the_loop():
    parts = partition_shear_building([M] * 8, [K] * 8, [C] * 8, 2)
    errs = {}
    for kind, n in (("full", None), ("modal", 3), ("guyan", 4)):
        rec, ref = ideal_loop(parts, SEED_CASES[5], duration=6.0, top=reduce_top(parts.top, kind, n))
        errs[kind] = worst_error(rec, ref, parts)
    assert errs["full"] < 0.2
    assert errs["modal"] < 1.0
    assert errs["full"] < errs["guyan"] < 15.0


def test_reduce_top_rejects_bad_requests():
    with pytest.raises(InputError, match="retained DOFs"):
        reduce_top(top_of(3), "modal", 4)
    with pytest.raises(InputError, match="full, guyan or modal"):
        reduce_top(top_of(3), "spectral", 2)


def test_partition_argument_checks():
    parts = three_storey()
    top = reduce_top(parts.top)
    ti = make_integrator("cr", top.structure.M, top.structure.C, top.structure.K, 1e-3)
    with pytest.raises(InputError, match="history_window"):
        UnifiedPartition(LoadSplit(), M, top, ti, np.zeros(10), history_window=2)
    with pytest.raises(InputError, match="top_coupling"):
        UnifiedPartition(LoadSplit(), M, top, ti, np.zeros(10), top_coupling="force")
    with pytest.raises(InputError, match="together"):
        UnifiedPartition(LoadSplit(), M, top, ti, np.zeros(10), base=parts.base)
    assert math.isclose(UnifiedPartition(LoadSplit(0.77, 0, 0), M, top, ti, np.zeros(10)).m_p,
                        0.23 * M)
