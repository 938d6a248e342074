"""The 9-storey benchmark of seed 002's Case II (vlab.labs.lehigh.benchmark9) against eigen analysis
done here with numpy alone, the seed's printed figures and the benchmark's published frequencies."""

import numpy as np
import pytest

from vlab.hybrid.reference import simulate_linear
from vlab.labs.lehigh import benchmark9 as b9
from vlab.labs.lehigh import K_FRAME, LEHIGH_9STORY
from vlab.motion import load_motion
from vlab.params import ParamSet


def modes(m, k):
    """Natural frequencies (Hz) and mode shapes from the eigenproblem of M⁻¹K (numpy only)."""
    ev, phi = np.linalg.eig(np.linalg.solve(m, k))
    order = np.argsort(ev.real)
    return np.sqrt(ev.real[order]) / (2 * np.pi), phi.real[:, order]


def whole(model="seed-matrices"):
    return LEHIGH_9STORY.whole(ParamSet(LEHIGH_9STORY.PARAMS, {"structure.model": model}))


def test_matrices_are_the_seeds_print():
    k, c = b9.stiffness() / 1e3, b9.damping() / 1e3
    # legible entries of K_AS,CII (kN/m)
    np.testing.assert_allclose(np.diag(k), [8.7e3, 4.8e4, 7.4e4, 7.8e4, 6.9e4, 5.6e4, 4.5e4,
                                            3.9e4, 1.9e4], rtol=0.015)
    np.testing.assert_allclose(np.diag(k, 1), [-9.6e3, -2.7e4, -3.9e4, -3.8e4, -3.1e4, -2.5e4,
                                               -2.0e4, -1.9e4])
    assert k[0, 2] == -9.4e3 and np.allclose(k, k.T)
    assert np.linalg.eigvalsh(k).min() < 0                      # the substructure alone: indefinite
    w = whole()
    assert np.linalg.eigvalsh(w.K).min() > 0                    # the whole structure: definite
    # C: legible diagonal and first sub-diagonal, symmetric, positive definite
    np.testing.assert_allclose(np.diag(c), [92, 132, 162, 184, 173, 156, 141, 128, 89])
    np.testing.assert_allclose(np.diag(c, -1), [-37, -40, -60, -62, -54, -49, -45, -50])
    assert np.allclose(c, c.T) and np.linalg.eigvalsh(c).min() > 0
    np.testing.assert_allclose(np.diag(b9.mass()) / 1e3, [109, 107, 107, 110, 110, 110, 110, 110, 118])


def test_frequencies_unchanged():
    """Regression guard, not validation: vlab's own modes of the printed matrices (0.484 /
    1.251 / 2.044 Hz, in the module docstring and docs/lehigh_seed_tables.md) stay put."""
    w = whole()
    f, _ = modes(w.M, w.K)
    np.testing.assert_allclose(f[:3], [0.484, 1.251, 2.044], atol=0.001)   # the printed digits
    np.testing.assert_allclose(f[:3], b9.frequencies_hz(w.M, w.K)[:3], rtol=1e-9)


def test_frequencies_against_the_published_sac_frame():
    """The truth: the SAC 9-storey moment frame of the benchmark (Ohtori et al. 2004), 0.443 /
    1.18 / 2.05 Hz. The seed's printed matrices are not that frame: the module docstring states
    the misfit, "1.09× its first frequency, modal ratios 2.59 and 4.23 against 2.66 and 4.63"
    (measured 1.0915, 2.586, 4.226). The print's two significant digits move the first three
    frequencies by at most ±2.1 / ±1.7 / ±0.8 % (every K entry varied within its rounding), so
    the 9 % is the model's, not the print's. Bounds: ±0.01 on each stated figure (2× its
    rounding); a model 3 % stiffer or with another mode order fails."""
    w = whole()
    f, _ = modes(w.M, w.K)
    sac = np.array(b9.SAC9_FREQUENCIES_HZ)
    assert (sac[1] / sac[0], sac[2] / sac[0]) == pytest.approx((2.66, 4.63), abs=0.005)
    assert f[0] / sac[0] == pytest.approx(1.09, abs=0.01)
    assert f[1] / f[0] == pytest.approx(2.59, abs=0.01)
    assert f[2] / f[0] == pytest.approx(4.23, abs=0.01)


def test_the_printed_damping_is_near_classical():
    w = whole()
    f, phi = modes(w.M, w.K)
    # the printed C on the whole structure's modes: 3.2–3.4 % in the first eight
    zeta = np.diag(phi.T @ w.C @ phi) / (4 * np.pi * f * np.diag(phi.T @ w.M @ phi))
    assert np.all((zeta[:8] > 0.031) & (zeta[:8] < 0.034))


def test_soft_first_storey_and_why_not_095_hz():
    w = whole()
    storey1 = w.K[0].sum()                                       # floor 1's spring to the ground
    assert storey1 == pytest.approx(21.1e6, rel=0.01) and storey1 < 0.6 * b9.UPPER_STOREY_K[0]
    # upper bound: storeys 1–3 rigid, the printed storey springs of storeys 4–9 (closed chain)
    ks = b9.UPPER_STOREY_K
    kc = np.diag(ks + np.append(ks[1:], 0.0)) - np.diag(ks[1:], 1) - np.diag(ks[1:], -1)
    bound = modes(np.diag(b9.MASS[3:]), kc)[0][0]
    assert bound == pytest.approx(b9.upper_storeys_bound_hz(), rel=1e-9)
    assert modes(w.M, w.K)[0][0] < bound < 0.95 / 1.4            # 0.95 Hz is out of reach
    assert b9.dbf_share_of_lower_storeys(K_FRAME) < 0.5          # not the seed's "over 90 %"


def test_peak_drift_is_in_the_first_storey_uncontrolled():
    """Seed: 'for each excitation, the peak interstory drift occurred at the first floor'."""
    w = whole()
    dt = 1 / 256
    for spec in ("synthetic:clough-penzien?duration=20&omega_g=15.6&zeta_g=0.6&seed=1940",
                 "synthetic:kanai-tajimi?duration=20&omega_g=10&zeta_g=0.4&seed=3"):
        ug = load_motion(spec).scaled_to_pga(0.045).resampled(dt).acc
        x = simulate_linear(w.linear(), ug, dt)[0][:, :9]
        drift = np.abs(np.diff(np.column_stack([np.zeros(len(ug)), x]), axis=1)).max(axis=0)
        assert np.argmax(drift) == 0


def test_shear_idealisation_stays_available():
    w = whole("shear-idealisation")
    assert modes(w.M, w.K)[0][0] == pytest.approx(0.308, abs=0.003)


def test_k11_reading_is_selectable_and_moves_the_peak_drift_up():
    """``structure.model=seed-matrices-k11``: K11 = 8.7e4 kN/m, a substructure positive definite by
    itself, the whole structure at 0.526 Hz, and the uncontrolled peak drift no longer in storey 1."""
    w = whole("seed-matrices-k11")
    ka = LEHIGH_9STORY.analytical(ParamSet(LEHIGH_9STORY.PARAMS,
                                           {"structure.model": "seed-matrices-k11"}))[2]
    assert ka[0, 0] == b9.K11_ALTERNATIVE and np.linalg.eigvalsh(ka).min() > 0
    assert modes(w.M, w.K)[0][0] == pytest.approx(0.526, abs=0.002)
    dt = 1 / 256
    ug = load_motion("synthetic:clough-penzien?duration=20&omega_g=15.6&zeta_g=0.6&seed=1940"
                     ).scaled_to_pga(0.045).resampled(dt).acc
    x = simulate_linear(w.linear(), ug, dt)[0][:, :9]
    drift = np.abs(np.diff(np.column_stack([np.zeros(len(ug)), x]), axis=1)).max(axis=0)
    assert np.argmax(drift) > 2
