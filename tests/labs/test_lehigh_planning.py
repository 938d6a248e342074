"""The Lehigh labs before lab time (vlab.labs.lehigh.planning): ``vlab identify`` of the three
coupled actuators.

Truth for the 3 × 3 matrix measured with noise (H = S_ry S_ru⁻¹, Welch segments) is an
independent experiment on the same set-up: periodic multisines, one actuator excited at a
time, whose DFT is exact at the excited lines (no leakage, no spectral estimator;
vlab.identification.periodic_frf). It is not an independent *model*: the loops contain the MR
dampers (nonlinear), which no linearisation here reproduces; the comparison shows the
identification's estimate is the system's response at the test's level. Tolerance 10 % of the
diagonal's magnitude (on every element, the couplings included) and 5° on the diagonal, over
0.5–20 Hz, the band the lab's compensators are fitted on (tracking.fit_hz) holding the frame's
modes.

An independent *model* as well: the servo loops' own linearisation
(vlab.labs.lehigh.servo_model.servo_matrix_frf, built with vlab.linearisation from the specimen
file as the shake-table kind's rig_frf is), the MR dampers in it as their own describing
functions at the identification's command and stroke, the valves' orifices about the
excitation's operating point; 10 % / 5° on the diagonal, and each coupling's error within 10 %
of the geometric mean of its two diagonal terms.
"""

import csv
import json

import numpy as np
import pytest

from vlab import identification as ident
from vlab.labs import get_preset
from vlab.labs.lehigh import commissioning
from vlab.params import ParamSet
from vlab.planning import identify_lab

PERIOD_S = 2.0
PERIODS = 4

def _seed(preset, overrides=None):
    """The seed's Lehigh lab and the run's values as its parameters (LehighAnalysis.lehigh_params)."""
    analysis = preset.kind.analysis
    return analysis.seed_lab, analysis.lehigh_params(ParamSet(preset.params, overrides or {}))



def _multisine(n_period, dt, rms, seed):
    """Schroeder-phased multisine on every DFT line 0.5–40 Hz of one period, ``rms`` m."""
    f = np.fft.rfftfreq(n_period, dt)
    lines = np.flatnonzero((f >= 0.4) & (f <= 40.0))
    phase = -np.pi * np.arange(lines.size) * (np.arange(lines.size) + 1) / lines.size
    spec = np.zeros(f.size, complex)
    spec[lines] = np.exp(1j * (phase + np.random.default_rng(seed).uniform(0, 0.1, lines.size)))
    x = np.fft.irfft(spec, n_period)
    return x * rms / np.std(x)


@pytest.mark.slow
def test_identify_lehigh_3story_matrix_against_periodic_experiments(tmp_path):
    pre = get_preset("lehigh-3story")
    lab, p = _seed(pre)
    out = identify_lab("lehigh-3story", tmp_path)
    res = lab.identify(p)
    dt, _ = lab.loop_steps(p)
    n_per = int(round(PERIOD_S / dt))
    base = _multisine(n_per, dt, p["identification.rms_m"], 3)
    inputs, outputs = [], []
    for j in range(3):
        u = np.zeros((n_per * (PERIODS + 1), 3))
        u[:, j] = np.tile(base, PERIODS + 1)
        uu, d, _ = commissioning.servo_identification_run(lab, p, None, 77 + j, commands=u)
        inputs.append(uu)
        outputs.append(d)
    f_p, h_p = ident.periodic_frf(inputs, outputs, n_per, dt, skip=1)
    sel = (f_p >= 0.5) & (f_p <= 20.0)
    names = ("act1", "act2", "act3")
    worst_mag, worst_ph = 0.0, 0.0
    for j, a_in in enumerate(names):
        for i, a_out in enumerate(names):
            frf = res["pairs"][f"{a_in}.command->{a_out}.lvdt"]
            fq = f_p[sel]
            h = np.interp(fq, frf.freq_hz, frf.H.real) + 1j * np.interp(fq, frf.freq_hz, frf.H.imag)
            ref = h_p[sel, i, j]
            scale = np.abs(h_p[sel, i, i])                    # relative to the diagonal
            worst_mag = max(worst_mag, float(np.max(np.abs(h - ref) / scale)))
            if i == j:
                worst_ph = max(worst_ph, float(np.max(np.abs(np.degrees(np.angle(h / ref))))))
    print(f"lehigh-3story 3x3: worst |H - H_periodic| / |H_ii| {worst_mag:.3f}, "
          f"worst diagonal phase {worst_ph:.2f} deg")
    assert worst_mag < 0.10 and worst_ph < 5.0
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 3 * 9 and "act2.command->act3.lvdt.coherence" in header
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["fit_error_pct"] < 5.0 and doc["plant"]["matrix_model_fit_error_pct"] < 5.0
    assert "specimen on" in doc["assumptions"]


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["lehigh-3story", "lehigh-9story"])
def test_identify_matrix_against_the_servo_loops_linearisation(preset):
    """The measured 3 × 3 matrix against servo_matrix_frf at the identification's operating
    point over 0.5–20 Hz: the DBF linearised over all its joints from the specimen file, the
    oil columns on their transmissions, the valves (orifices at the noise's spool and load
    statistics: spool RMS ≈ 0.10, K_c ≈ 1.3e-10 m³/(s·Pa), 65 × the leakage), the spool lags,
    the P + differential-pressure servos, the hold; the MR dampers at 2.5 V as their describing
    functions at each frequency (pre-yield: ≈ 3.5e7 N/m and 1.3e7 N·s/m at 1 Hz, 2e8 N/m at 20
    Hz; stroke amplitude 0.21 and 0.25 mm from the model). Diagonal within 10 % / 5°; each coupling
    |H_ij − M_ij| ≤ 0.1 sqrt(|M_ii| |M_jj|) (all in m/m, every command excited alike).

    Measured: 3-story 1.6 % / 0.9°, 0.8 % / 0.6°, 1.0 % / 0.3°, couplings 0.018; 9-story 1.7 % /
    1.1°, 0.9 % / 0.7°, 1.2 % / 0.4°, couplings 0.021. Without the dampers in the model act1's
    loop is 8.1 % off (3-story; 12.6 % on the 9-story), so the check does see them."""
    from vlab.labs.lehigh import servo_model as sm
    pre = get_preset(preset)
    lab, p = _seed(pre)
    res = lab.identify(p)
    names = ("act1", "act2", "act3")
    band = res["pairs"]["act1.command->act1.lvdt"].band(0.5, 20.0)
    f = band.freq_hz
    H = np.empty((f.size, 3, 3), complex)
    for j, a_in in enumerate(names):
        for i, a_out in enumerate(names):
            H[:, i, j] = res["pairs"][f"{a_in}.command->{a_out}.lvdt"].band(0.5, 20.0).H
    op = {}
    M = sm.servo_matrix_frf(lab, p, f, True, sm.identification_excitation(lab, p), op)
    diag = np.abs(np.einsum("fii->fi", M))
    worst = []
    for i in range(3):
        r = H[:, i, i] / M[:, i, i]
        worst.append((float(np.max(np.abs(np.abs(r) - 1))),
                      float(np.max(np.abs(np.angle(r, deg=True))))))
    coupling = np.abs(H - M) / np.sqrt(diag[:, :, None] * diag[:, None, :])
    coupling[:, range(3), range(3)] = 0.0
    print(f"{preset} vs the servo loops' linearisation: diagonal {worst}, couplings "
          f"{float(coupling.max()):.4f}, operating point {op}")
    for mag, ph in worst:
        assert mag < 0.10 and ph < 5.0
    assert float(coupling.max()) < 0.10
    assert 0.0 < op["damper_amplitude_m"] < 1e-3        # in the dampers' pre-yield range


# ---------------------------------------------------------------------------- stability
@pytest.mark.parametrize("lab_id", ["lehigh-3story", "lehigh-9story"])
def test_zero_delay_return_difference_is_the_whole_structure(lab_id):
    """det(D_N + Z) = 0 at the roots of the whole structure without dampers (lab.whole): the
    impedance and the interface DOFs are the partition's."""
    from vlab.labs.lehigh.planning import frame_impedance
    from vlab.stability import _quadratic_eigs
    pre = get_preset(lab_id)
    lab, p = _seed(pre)
    w = lab.whole(p)
    roots = _quadratic_eigs(w.M, w.C, w.K)
    roots = roots[(np.abs(roots) < 2 * np.pi * 60) & (roots.imag > 0)]
    ma, ca, ka = lab.analytical(p)
    z = frame_impedance(lab, p)(roots)
    for s, zs in zip(roots, z):
        D = ma * s * s + ca * s + ka
        D[:3, :3] += zs
        sv = np.linalg.svd(D, compute_uv=False)
        assert sv[-1] < 1e-8 * sv[0], (s, sv[-1] / sv[0])


@pytest.mark.slow
def test_stability_lehigh_3story_states_the_critical_delay_and_margin():
    from vlab.planning import stability_lab
    s = stability_lab("lehigh-3story")
    print(f"lehigh-3story: critical {s['critical_delay_ms']:.3f} ms at "
          f"{s['critical_frequency_hz']:.2f} Hz, expected {s['expected_delay_ms']:.3f} ms "
          f"({s['compensator']})")
    assert 1.0 < s["critical_delay_ms"] < 20.0 and s["stable"] is True
    assert s["margin_ms"] == pytest.approx(s["critical_delay_ms"] - s["expected_delay_ms"])
    assert set(s["expected_delay_per_actuator_ms"]) == {"act1", "act2", "act3"}
    # the MR damper linearised at the test's operating point (the rehearsal's stroke and
    # currents), the dampers-removed figure beside it; the partition's own lag taken off
    assert "linearised" in s["dampers_assumption"] and "describing function" in s["assumptions"]
    (d,) = s["dampers_linearised"]
    assert d["stroke_amplitude_mm"] > 0.1 and d["k_eq_kn_m"] > 0 and d["c_eq_kn_s_m"] > 0
    assert 1.0 < s["critical_delay_dampers_removed_ms"] < 20.0
    assert s["integrator_lag_ms"] == pytest.approx(0.5 / 1.024, rel=0.01)
    assert s["rehearsal_s"] == 6.0
    # the loops' own delay (uncompensated, ≈ 13 ms identified) is well past the critical one:
    # the reason the lab compensates
    ident = get_preset("lehigh-3story").kind.identify(ParamSet(get_preset("lehigh-3story").params))
    assert min(ident["plant"]["channel_equivalent_delay_ms"].values()) > s["critical_delay_ms"]
