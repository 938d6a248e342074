"""berkeley-insulator before lab time (vlab.labs.berkeley_insulator.planning): ``vlab identify``
of the table with the insulator on.

Two truths for the noise-driven H1:

* the table's own linearisation at the identification's operating point
  (vlab.labs.berkeley_insulator.table_model: the platform and insulator linearised from the
  specimen file, the rollers' Coulomb friction as its random-input describing function
  ``c_eq = F_c sqrt(2/π)/σ_v`` with ``σ_v`` the table velocity's RMS under the identification's
  own command, the valve's orifice about its spool and load statistics, oil column, PID with ΔP
  feedback, hold and sample). Tolerance 10 % / 5° (the issue's) over 0.5–12 Hz, the band the
  lab uses: 1.25 × the whole structure's second mode (5.1 and 9.6 Hz). Measured: LVDT
  4.8 % / 1.5°, accelerometer 4.1 % / 1.8°, at σ_v = 0.067 m/s, c_eq = 12.0 kN·s/m; without
  the describing function 4.1 % / 4.1° (the insulator's mode too sharp). The estimate scatters
  line to line by the friction's distortion (coherence 0.98–0.99 above 10 Hz); the band means
  stay within 2.5 % / 2.6° up to 25 Hz.
* an independent experiment on the same set-up: a periodic random-phase multisine (six
  realisations averaged, the robust method of Pintelon & Schoukens) with the noise's own
  amplitude spectrum and displacement RMS, whose DFT is exact at the excited lines
  (vlab.identification.periodic_frf) — that the estimate is the set-up's response at the test's
  level, whatever the model. Tolerance 10 % / 5° over 0.5–12 Hz. Above it the motion's
  displacement spectrum (flat acceleration) leaves each multisine line a few µm, near the LVDT's
  noise and the friction's stick band: the periodic estimate scatters by ±10–20 % from line to
  line there, the Welch estimate does not.
"""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from vlab import identification as ident
from vlab.labs import get_preset
from vlab.labs import berkeley_insulator as bi
from vlab.labs.berkeley_insulator import planning as bi_planning
from vlab.labs.berkeley_insulator.planning import identification_command, rig_run
from vlab.params import ParamSet
from vlab.planning import identify_lab

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import pulse  # noqa: E402

PERIOD_S = 4.096
PERIODS = 3
REALISATIONS = 6


@pytest.fixture(scope="module")
def identified():
    """``bi.identify`` of the preset (262 s of the rig: ≈ 15 s)."""
    return bi.identify(bi.seed_params(ParamSet(get_preset("berkeley-insulator").params)))


@pytest.mark.slow
def test_identify_table_against_its_linearisation(identified):
    from vlab.labs.berkeley_insulator.table_model import TableLoopModel, table_frf
    p = bi.seed_params(ParamSet(get_preset("berkeley-insulator").params))
    lo, hi = bi_planning.CHECK_BAND_HZ
    disp = identified["pairs"]["table.command->table.disp"]
    acc = identified["pairs"]["table.command->table.acc"]
    f = disp.freq_hz
    sel = (f >= lo) & (f <= hi)
    op = {}
    h_disp, h_acc = table_frf(p, f[sel], op)
    assert op["converged"]
    # the describing function at its fixed point: c_eq = F_c sqrt(2/pi) / sigma_v
    assert op["c_eq_n_s_m"] == pytest.approx(
        p["table.friction"] * np.sqrt(2 / np.pi) / op["velocity_rms_m_s"], rel=1e-4)
    worst = {}
    for name, meas, model in (("disp", disp, h_disp), ("acc", acc, h_acc)):
        ratio = meas.H[sel] / model
        worst[name] = (float(np.max(np.abs(np.abs(ratio) - 1))),
                       float(np.max(np.abs(np.degrees(np.angle(ratio))))))
    print(f"berkeley-insulator table vs its linearisation {lo:g}-{hi:g} Hz, worst |mag err|, "
          f"|phase| deg: {worst}; sigma_v {op['velocity_rms_m_s']:.4g} m/s, c_eq "
          f"{op['c_eq_n_s_m']:.4g} N s/m, K_c {op['valve_gains'][1][0]:.3g} m^3/(s Pa)")
    for name, (mag, ph) in worst.items():
        assert mag < 0.10 and ph < 5.0, (name, mag, ph)
    # without the describing function (the rollers' viscous damping only) the insulator's
    # 5 Hz mode is too sharp: 4.1 % / 4.1° on the LVDT, against 4.8 % / 1.5° with it
    m = TableLoopModel(p)
    bare = np.exp(2j * np.pi * f[sel] * m.dt) * m.solve(f[sel], 0.0, op["valve_gains"])[:, 0]
    bare_phase = float(np.max(np.abs(np.angle(disp.H[sel] / bare, deg=True))))
    print(f"without the friction's describing function: LVDT phase {bare_phase:.2f} deg")
    assert worst["disp"][1] < 0.5 * bare_phase
    # at the identification's level the friction dominates the table joint's damping
    # (c_eq ≈ 6 × the rollers' viscous 2 kN s/m)
    assert op["c_eq_n_s_m"] > 5 * p["table.roller_damping"]
    # the fixed point's sigma_v against the rig's own table velocity under the same command
    # (its first 65 s; the LVDT differenced, its 5 um noise adds 0.5 %): measured 0.5 % apart,
    # and the velocity is Gaussian as the describing function assumes (kurtosis 2.94)
    dt, _ = bi.loop_steps(p)
    n = int(round(65.536 / dt))
    cmd = identification_command(p, int(round(bi_planning.IDENT_S / dt)), 7)[:n]
    x, _ = rig_run(p, cmd, 8)
    v = np.gradient(x, dt)[int(round(1.0 / dt)):]
    v = v - v.mean()
    print(f"table velocity RMS: rig {np.std(v):.4g} m/s, fixed point "
          f"{op['velocity_rms_m_s']:.4g} m/s; kurtosis {np.mean(v ** 4) / np.var(v) ** 2:.3g}")
    assert np.std(v) == pytest.approx(op["velocity_rms_m_s"], rel=0.03)
    assert abs(np.mean(v ** 4) / np.var(v) ** 2 - 3.0) < 0.3


@pytest.mark.slow
def test_identify_table_with_insulator_against_a_periodic_experiment(tmp_path, identified):
    p = bi.seed_params(ParamSet(get_preset("berkeley-insulator").params))
    out = identify_lab("berkeley-insulator", tmp_path)
    res = identified
    dt, _ = bi.loop_steps(p)
    n_per = int(round(PERIOD_S / dt))
    noise = identification_command(p, int(round(bi_planning.IDENT_S / dt)), 7)
    rms = float(np.std(noise))
    f, psd = signal.welch(noise, fs=1 / dt, nperseg=n_per)
    lines = np.flatnonzero((f >= 0.4) & (f <= 40.0))
    rng = np.random.default_rng(3)
    cmds, outs = [], []
    for r in range(REALISATIONS):     # random phases: the friction's distortion averages out
        spec = np.zeros(f.size, complex)
        spec[lines] = np.sqrt(psd[lines]) * np.exp(2j * np.pi * rng.uniform(size=lines.size))
        one = np.fft.irfft(spec, n_per)
        cmd = np.tile(one * rms / np.std(one), PERIODS + 1)
        x, a = rig_run(p, cmd, 5 + r)
        cmds.append(cmd)
        outs.append(np.column_stack([x, a]))
    f_p, h_p = ident.periodic_frf(cmds, outs, n_per, dt, skip=1)
    sel = (f_p >= 0.5) & (f_p <= 12.0) & np.isin(np.round(f_p / f[1]).astype(int), lines)
    worst = {}
    for k, pair in enumerate(("table.command->table.disp", "table.command->table.acc")):
        frf = res["pairs"][pair]
        fq = f_p[sel]
        h = np.interp(fq, frf.freq_hz, frf.H.real) + 1j * np.interp(fq, frf.freq_hz, frf.H.imag)
        ratio = h / h_p[sel, k, 0]
        worst[pair] = (float(np.max(np.abs(np.abs(ratio) - 1))),
                       float(np.max(np.abs(np.degrees(np.angle(ratio))))))
    print("berkeley-insulator table identification vs periodic, worst |mag err|, |phase| deg:",
          worst)
    for pair, (mag, ph) in worst.items():
        assert mag < 0.10 and ph < 5.0, (pair, mag, ph)
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert "table.command->table.acc.magnitude" in header and len(header) == 7
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["fit_error_pct"] < 10.0 and "insulator mounted" in doc["assumptions"]


# ---------------------------------------------------------------------------- stability
def test_zero_delay_loop_is_the_conventional_test():
    """D_s(s) + z(s) = 0 at the linearised conventional test's roots (support + insulator)."""
    from vlab.stability import _quadratic_eigs
    p = bi.seed_params(ParamSet(get_preset("berkeley-insulator").params))
    lin = bi.linearised_conventional(p).structure
    sup = bi.support_structure(p)
    z = bi.insulator_impedance(p)
    roots = _quadratic_eigs(lin.M, lin.C, lin.K)
    roots = roots[np.abs(roots) < 2 * np.pi * 200]          # the modes that matter
    d = sup.M[0, 0] * roots ** 2 + sup.C[0, 0] * roots + sup.K[0, 0] + z(roots)
    assert np.max(np.abs(d)) < 1e-6 * sup.K[0, 0]


@pytest.mark.slow
def test_no_delay_destabilises_the_partition_up_to_100_ms(tmp_path):
    """The prediction (loop gain < 1: stable for any delay) against the full simulation with
    the pure-delay table: after a broadband pulse the support's response decays at 12.5, 25,
    50 and 100 ms (the bisection's first steps over 0–100 ms find no unstable delay)."""
    from vlab.planning import stability_lab
    from vlab.rehearsal import rehearse
    from vlab.stability import growth_rate
    s = stability_lab("berkeley-insulator", compensator="none")
    assert s["stable_for_any_delay"] and s["critical_delay_ms"] == float("inf")
    assert s["peak_loop_gain"] < 1.0 and "no delay destabilises" in s["critical_delay_note"]
    motion = pulse(tmp_path / "pulse.csv")
    for tau in (12.5, 25.0, 50.0, 100.0):
        r = rehearse("berkeley-insulator", motion=motion, pga_g=0.1, duration=5, seed=1,
                     overrides={"table.model": "pure-delay", "table.delay_ms": tau})
        assert r.status == "completed", (tau, r.abort_reason)
        x = r.record["hybrid.support.disp"]
        tt = r.report["timing"]["dt_control_s"] * np.arange(len(x))
        g = growth_rate(tt[tt >= 1.0], x[tt >= 1.0], 0.2)
        print(f"berkeley-insulator pure-delay {tau} ms: growth {g:.3f} 1/s")
        assert g < 0, tau
