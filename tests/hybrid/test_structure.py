"""Structural models against closed forms and published figures."""

import dataclasses

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.hybrid.structure import (
    LinearStructure,
    damped_modes,
    modal_analysis,
    modal_damping,
    rayleigh_damping,
    shear_building,
    stiffness_proportional_damping,
)


def test_jhu_four_storey_first_mode_and_damping():
    # LABS.md (seed 001): m = 70 kg, k = 5e4 N/m, c = 187 N·s/m per storey → 1.48 Hz, 1.75 %.
    # The seed rounds to 0.01 Hz and 0.01 %; tolerances ±0.01 Hz and ±0.05 % (the brief's).
    s = shear_building([70.0] * 4, [5e4] * 4, [187.0] * 4)
    f, z = s.damped_modes()
    assert abs(f[0] - 1.48) <= 0.01
    assert abs(100 * z[0] - 1.75) <= 0.05


def test_uniform_shear_building_closed_form_all_modes():
    # Uniform n-storey shear building, fixed base, free top:
    # ω_j = 2 √(k/m) sin((2j−1)π / (2(2n+1))). Storey dashpots c ∝ k give C = (c/k) K, hence
    # ζ_j = (c/k) ω_j / 2. Both are exact: tolerance is round-off (1e-10 relative).
    n, m, k, c = 4, 70.0, 5e4, 187.0
    s = shear_building([m] * n, k, c)
    j = np.arange(1, n + 1)
    w = 2 * np.sqrt(k / m) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
    f_undamped, phi = s.modal_analysis()
    np.testing.assert_allclose(f_undamped, w / (2 * np.pi), rtol=1e-10)
    f, z = s.damped_modes()
    np.testing.assert_allclose(f, w / (2 * np.pi), rtol=1e-10)
    np.testing.assert_allclose(z, (c / k) * w / 2, rtol=1e-10)
    # mass normalisation and the sign convention
    np.testing.assert_allclose(phi.T @ s.M @ phi, np.eye(n), atol=1e-12)
    assert np.all(phi[np.argmax(np.abs(phi), axis=0), range(n)] > 0)


def test_two_dof_closed_form_frequencies():
    # m1 m2 ω⁴ − (m1 k2 + m2 (k1 + k2)) ω² + k1 k2 = 0 for a 2-storey shear building.
    m1, m2, k1, k2 = 1200.0, 800.0, 3.0e6, 1.7e6
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = np.sort(np.roots([a, b, c]).real)
    s = shear_building([m1, m2], [k1, k2])
    np.testing.assert_allclose(s.modal_analysis()[0], np.sqrt(w2) / (2 * np.pi), rtol=1e-10)
    assert s.K[0, 0] == k1 + k2 and s.K[0, 1] == -k2 and s.K[1, 1] == k2


def test_vrths_benchmark_case1_frequencies():
    # LABS.md: the vRTHS reference structure, 1000 kg per floor → 3.61, 16.0, 38.1 Hz (as printed,
    # to the printed digits: ±0.005 Hz on 3.61, ±0.05 Hz on 16.0 and 38.1).
    K = np.array([[26054883.88, -23133938.88, 5937035.46],
                  [-23133938.88, 32560774.19, -14419970.78],
                  [5937035.46, -14419970.78, 9267275.51]])
    f, _ = modal_analysis(1000.0 * np.eye(3), K)
    assert abs(f[0] - 3.61) <= 0.005
    assert abs(f[1] - 16.0) <= 0.05
    assert abs(f[2] - 38.1) <= 0.05


def _five_storey():
    return shear_building([3.2e4, 3.0e4, 2.9e4, 2.7e4, 2.2e4], [6.0e7, 5.2e7, 4.8e7, 4.0e7, 3.1e7])


def test_rayleigh_damping_exact_at_both_frequencies():
    # ζ(ω) = a0/(2ω) + a1 ω/2 is met exactly at the chosen frequencies; measured from the
    # state-space eigenvalues (independent of the Rayleigh formula). Round-off tolerance.
    s = _five_storey()
    f = s.modal_analysis()[0]
    C = rayleigh_damping(s.M, s.K, 0.05)  # default: modes 1 and 2
    fd, z = damped_modes(s.M, C, s.K)
    np.testing.assert_allclose(fd, f, rtol=1e-10)  # classical damping: ω unchanged
    np.testing.assert_allclose(z[:2], [0.05, 0.05], rtol=1e-9)
    # Between the two frequencies ζ < 0.05, above them ζ grows (the Rayleigh curve).
    assert np.all(z[2:] > 0.05) and np.all(np.diff(z[2:]) > 0)
    # Chosen frequencies (modes 1 and 4), different ratios per frequency.
    C = rayleigh_damping(s.M, s.K, (0.02, 0.04), freqs_hz=(f[0], f[3]))
    z = damped_modes(s.M, C, s.K)[1]
    np.testing.assert_allclose([z[0], z[3]], [0.02, 0.04], rtol=1e-9)
    # A single DOF: ζ split between mass and stiffness terms, exact at its frequency.
    C1 = rayleigh_damping([[2.0]], [[800.0]], 0.03)
    assert damped_modes([[2.0]], C1, [[800.0]])[1][0] == pytest.approx(0.03, rel=1e-12)


def test_modal_damping_exact_per_mode():
    s = _five_storey()
    zetas = [0.05, 0.04, 0.03, 0.03, 0.02]
    C = modal_damping(s.M, s.K, zetas)
    f, z = damped_modes(s.M, C, s.K)
    np.testing.assert_allclose(f, s.modal_analysis()[0], rtol=1e-10)
    np.testing.assert_allclose(z, zetas, rtol=1e-9)
    np.testing.assert_allclose(C, C.T, atol=0)


def test_stiffness_proportional_damping_grows_with_frequency():
    s = _five_storey()
    f = s.modal_analysis()[0]
    C = stiffness_proportional_damping(s.M, s.K, 0.02)
    z = damped_modes(s.M, C, s.K)[1]
    np.testing.assert_allclose(z, 0.02 * f / f[0], rtol=1e-9)  # ζ_j = ζ ω_j/ω_1, exact
    z = damped_modes(s.M, stiffness_proportional_damping(s.M, s.K, 0.02, freq_hz=f[2]), s.K)[1]
    assert z[2] == pytest.approx(0.02, rel=1e-9)


def test_damped_modes_sdof_closed_form_including_overdamped():
    # λ = −ζω ± iω√(1−ζ²) (ζ < 1) or −ζω ± ω√(ζ²−1) (ζ > 1): both give back ω and ζ exactly.
    m, k = 3.0, 1.2e4
    w = np.sqrt(k / m)
    for zeta in (0.0, 0.02, 0.7, 1.5, 4.0):
        f, z = damped_modes([[m]], [[2 * zeta * m * w]], [[k]])
        assert f[0] == pytest.approx(w / (2 * np.pi), rel=1e-9)
        assert z[0] == pytest.approx(zeta, rel=1e-9, abs=1e-12)


def test_damped_modes_non_classical_satisfies_characteristic_equation():
    # One dashpot on floor 1 only: non-classical. Each reported (ω, ζ) must be a root of
    # det(λ² M + λ C + K) = 0 with λ = ω(−ζ + i√(1−ζ²)).
    s = shear_building([1000.0, 1000.0, 800.0], [2e6, 1.8e6, 1.5e6])
    C = np.zeros((3, 3))
    C[0, 0] = 4000.0
    f, z = damped_modes(s.M, C, s.K)
    for fj, zj in zip(f, z):
        w = 2 * np.pi * fj
        lam = w * (-zj + 1j * np.sqrt(1 - zj ** 2))
        D = lam ** 2 * s.M + lam * C + s.K
        assert abs(np.linalg.det(D)) <= 1e-9 * np.linalg.norm(s.K, 2) ** 3
    assert np.all(z > 0) and len(set(np.round(z, 6))) == 3  # not a proportional pattern


def test_submatrix_and_names():
    s = shear_building([1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0], [1.0, 2.0, 3.0, 4.0])
    sub = s.submatrix(["floor2", 3])
    assert sub.dof_names == ("floor2", "floor4")
    np.testing.assert_array_equal(sub.M, np.diag([2.0, 4.0]))
    np.testing.assert_array_equal(sub.K, [[50.0, 0.0], [0.0, 40.0]])
    np.testing.assert_array_equal(sub.iota, [1.0, 1.0])
    with pytest.raises(InputError, match="unknown DOF 'roof'"):
        s.submatrix(["roof"])
    with pytest.raises(InputError, match="repeats"):
        s.submatrix([1, 1])
    with pytest.raises(InputError, match="out of range"):
        s.submatrix([4])


def test_structure_is_frozen_and_read_only():
    s = shear_building([1.0, 2.0], [10.0, 20.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.M = np.eye(2)
    with pytest.raises(ValueError):
        s.K[0, 0] = 1.0
    s2 = dataclasses.replace(s, C=rayleigh_damping(s.M, s.K, 0.05))
    assert s2.damped_modes()[1][0] == pytest.approx(0.05)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=np.ones((2, 3))), r"K must be a square matrix \(N/m\): expected shape \(2, 2\), found \(2, 3\)"),
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=[[2.0, -1.0], [-1.5, 2.0]]), "K must be symmetric"),
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=[[1.0, 2.0], [2.0, 1.0]]), "K must be positive definite: its smallest eigenvalue is -1"),
        (dict(M=np.diag([1.0, 0.0]), C=np.zeros((2, 2)), K=np.eye(2)), "M must be positive definite"),
        (dict(M=np.eye(2), C=-np.eye(2), K=np.eye(2)), "C must be positive semi-definite"),
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=np.eye(2), iota=[1.0]), r"iota.*expected shape \(2,\)"),
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=np.eye(2), dof_names=["a", "a"]), "unique"),
        (dict(M=np.eye(2), C=np.zeros((2, 2)), K=[[1.0, np.nan], [np.nan, 1.0]]), "NaN"),
    ],
)
def test_linear_structure_rejects_bad_matrices(kwargs, message):
    with pytest.raises(InputError, match=message):
        LinearStructure(**kwargs)


def test_builders_reject_bad_values():
    with pytest.raises(InputError, match=r"masses\[1\] = -1.0 kg"):
        shear_building([1.0, -1.0], [1.0, 1.0])
    with pytest.raises(InputError, match="stiffnesses must have 2 entries"):
        shear_building([1.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(InputError, match="zetas must be one damping ratio or 2"):
        modal_damping(np.eye(2), np.eye(2), [0.1, 0.1, 0.1])
    with pytest.raises(InputError, match="distinct frequencies"):
        rayleigh_damping(np.eye(2), np.eye(2), (0.01, 0.02), freqs_hz=(1.0, 1.0))
    with pytest.raises(InputError, match="freqs_hz must be two frequencies > 0 Hz"):
        rayleigh_damping(np.eye(2), np.eye(2), 0.02, freqs_hz=(0.0, 1.0))
