"""Guyan and modal condensation of a 10-storey shear building."""

import dataclasses

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.hybrid.condensation import guyan, modal_reduction
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import damped_modes, modal_damping, rayleigh_damping, shear_building

# Non-uniform 10-storey building: masses 18 → 10 t, storey stiffnesses 40 → 15 MN/m upwards.
MASSES = np.array([1.8, 1.7, 1.7, 1.6, 1.5, 1.5, 1.4, 1.3, 1.2, 1.0]) * 1e4
STIFF = np.array([4.0, 3.8, 3.6, 3.3, 3.0, 2.8, 2.5, 2.2, 1.8, 1.5]) * 1e7


@pytest.fixture
def building():
    s = shear_building(MASSES, STIFF)
    return dataclasses.replace(s, C=rayleigh_damping(s.M, s.K, 0.05))


def test_guyan_every_other_floor_first_three_modes(building):
    # Keep floors 2, 4, 6, 8, 10. Guyan is a Rayleigh–Ritz reduction on static shapes, so each
    # reduced frequency is an upper bound of the exact one (checked), and the error grows
    # with the ratio of the mode's frequency to the lowest frequency of the structure with
    # the masters fixed (8.35 Hz here, against 1.19, 3.09, 4.94 Hz). Measured errors:
    # 0.40 %, 2.33 %, 5.04 %; tolerances 0.5 %, 2.5 %, 5.5 % (the measured values rounded up,
    # so a change of the reduction shows).
    f = building.modal_analysis()[0]
    reduced, T = guyan(building, ["floor2", "floor4", "floor6", "floor8", "floor10"])
    fr = reduced.modal_analysis()[0]
    err = 100 * (fr[:3] / f[:3] - 1)
    assert np.all(err >= -1e-9)  # upper bounds
    assert np.all(err <= [0.5, 2.5, 5.5]), err
    assert np.all(np.diff(err) > 0)  # the error grows with the mode number
    assert reduced.dof_names == ("floor2", "floor4", "floor6", "floor8", "floor10")
    # The slaves' rows: a floor between two masters follows their stiffness-weighted average,
    # x_i = (k_i x_{i−1} + k_{i+1} x_{i+1}) / (k_i + k_{i+1}); floor 1 sits on the ground.
    i = 2  # floor3 between floor2 (master 0) and floor4 (master 1)
    expected = np.zeros(5)
    expected[0], expected[1] = STIFF[2] / (STIFF[2] + STIFF[3]), STIFF[3] / (STIFF[2] + STIFF[3])
    np.testing.assert_allclose(T[i], expected, rtol=1e-12)
    np.testing.assert_allclose(T[0], [STIFF[1] / (STIFF[0] + STIFF[1]), 0, 0, 0, 0], rtol=1e-12)


def test_guyan_is_exact_for_static_loads_on_the_masters(building):
    # x_m = K_r⁻¹ f_m equals the masters' part of K⁻¹ F when the slaves carry no load: exact.
    masters = [1, 3, 5, 7, 9]
    reduced, T = guyan(building, masters)
    f_m = np.array([1.0, -2.0, 3.0, 0.5, 4.0]) * 1e4
    F = np.zeros(10)
    F[masters] = f_m
    x_full = np.linalg.solve(building.K, F)
    np.testing.assert_allclose(np.linalg.solve(reduced.K, f_m), x_full[masters], rtol=1e-10)
    np.testing.assert_allclose(T @ np.linalg.solve(reduced.K, f_m), x_full, rtol=1e-10)
    # Load-consistent influence vector: M_r ι_r = Tᵀ M ι.
    np.testing.assert_allclose(reduced.M @ reduced.iota, T.T @ building.M @ building.iota, rtol=1e-10)


def test_guyan_keeping_everything_is_the_identity(building):
    reduced, T = guyan(building, list(range(10)))
    np.testing.assert_allclose(T, np.eye(10), atol=0)
    np.testing.assert_allclose(reduced.K, building.K, rtol=1e-14)
    np.testing.assert_allclose(reduced.iota, np.ones(10), rtol=1e-12)


def test_modal_reduction_keeps_the_first_three_modes_exactly(building):
    # Projection on the exact mode shapes: the kept frequencies are the full ones (round-off),
    # M_r = I, K_r = diag(ω²), classical (Rayleigh) damping stays diagonal with ζ = 5 % at
    # modes 1 and 2.
    f = building.modal_analysis()[0]
    reduced, T = modal_reduction(building, 3)
    np.testing.assert_allclose(reduced.modal_analysis()[0], f[:3], rtol=1e-10)
    np.testing.assert_allclose(reduced.M, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(reduced.K, np.diag((2 * np.pi * f[:3]) ** 2), rtol=1e-10, atol=1e-6)
    offdiag = reduced.C - np.diag(np.diag(reduced.C))
    assert np.max(np.abs(offdiag)) <= 1e-10 * np.max(np.abs(reduced.C))
    z = damped_modes(reduced.M, reduced.C, reduced.K)[1]
    np.testing.assert_allclose(z[:2], 0.05, rtol=1e-9)
    assert reduced.dof_names == ("mode1", "mode2", "mode3")
    assert T.shape == (10, 3)


def test_modal_participation_and_response(building):
    # ι_r are the participation factors Γ = Φᵀ M ι; over all modes Σ Γ_j² = ιᵀ M ι (the total
    # mass, 147 t): an identity of mass-normalised modes. With 3 modes the effective modal mass
    # is most of it, and the roof response to a ground motion is close to the full one.
    reduced_all, _ = modal_reduction(building, 10)
    assert np.sum(reduced_all.iota ** 2) == pytest.approx(MASSES.sum(), rel=1e-10)
    reduced, T = modal_reduction(dataclasses.replace(building, C=modal_damping(building.M, building.K, 0.05)), 3)
    assert np.sum(reduced.iota ** 2) / MASSES.sum() > 0.9
    rng = np.random.default_rng(7)
    dt = 0.005
    ug = np.convolve(rng.normal(size=2000), np.ones(20) / 20, mode="same")  # content below ≈ 10 Hz
    full = dataclasses.replace(building, C=modal_damping(building.M, building.K, 0.05))
    x_full = simulate_linear(full, ug, dt)[0]
    q = simulate_linear(reduced, ug, dt)[0]
    x_red = q @ T.T
    # Roof displacement, dominated by the first modes: within 2 % RMS (measured 0.7 %; effective modal mass of 3 modes 95 %).
    roof_err = np.sqrt(np.mean((x_red[:, 9] - x_full[:, 9]) ** 2) / np.mean(x_full[:, 9] ** 2))
    assert roof_err < 0.02


def test_bad_selections(building):
    with pytest.raises(InputError, match="unknown DOF 'floor11'"):
        guyan(building, ["floor11"])
    with pytest.raises(InputError, match="empty"):
        guyan(building, [])
    with pytest.raises(InputError, match="n_modes must be an integer from 1 to 10"):
        modal_reduction(building, 11)
    with pytest.raises(InputError, match="n_modes must be an integer from 1 to 10"):
        modal_reduction(building, 0)
