"""lehigh-3story / lehigh-9story delay stability (vlab.labs.lehigh.planning) against the full
simulation: the pure-delay actuators (``actuator.model=pure-delay``), bisection on the delay at
which the rehearsal first goes unstable after a ground pulse.

Tolerance 10 % (the issue's): the prediction linearises the MR dampers (a describing function
at the test's stroke amplitude and currents, or under the semi-active law at the critical mode)
and the frame; the simulation integrates the nonlinear dampers, the semi-active law and the
discrete loop.
"""

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from vlab.labs import get_preset
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import bisection as db  # noqa: E402

#: the pulse test's peak ground acceleration, g (damper strokes ≈ 0.02–1 mm: pre-yield)
PGA_G = 0.05
#: the probe run's delay (stable in every case), ms, and the part of its record left out, s
PROBE_MS = 1.0
PROBE_SKIP_S = 0.5

def _seed(preset, overrides=None):
    """The seed's Lehigh lab and the run's values as its parameters (LehighAnalysis.lehigh_params)."""
    analysis = preset.kind.analysis
    return analysis.seed_lab, analysis.lehigh_params(ParamSet(preset.params, overrides or {}))



def _run(lab_id, motion, overrides, tau_ms):
    return rehearse(lab_id, motion=motion, pga_g=PGA_G, duration=5, seed=1,
                    overrides={**overrides, "actuator.model": "pure-delay",
                               "actuator.delay_ms": tau_ms})


def _grows(lab_id, motion, overrides, tau_ms, f_cr):
    """Whether a floor's motion near the crossing grows after the pulse (a stop counts)."""
    r = _run(lab_id, motion, overrides, tau_ms)
    if r.status != "completed":
        return True
    dt = r.report["timing"]["dt_control_s"]
    return any(db.grows_near(r.record[f"act{i}.measured"], dt, f_cr) for i in (1, 2, 3))


def _predictions(lab_id, motion, overrides):
    """Dampers removed, and linearised at the pulse test's operating point (a probe run)."""
    from vlab.labs.lehigh import planning as pl
    preset = get_preset(lab_id)
    lab, p = _seed(preset, overrides)
    probe = _run(lab_id, motion, overrides, PROBE_MS)
    assert probe.status == "completed", probe.abort_reason
    op = pl.damper_operating_point(lab, probe.record, probe.report["timing"]["dt_control_s"],
                                   PROBE_SKIP_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pl.predicted_critical_delay(lab, p), pl.predicted_critical_delay(lab, p, op)


# ------------------------------------------------------------------ the pure-delay actuators
def test_pure_delay_actuators_impose_the_target_delay_late():
    """``actuator.model=pure-delay``: each floor sits at its target of 2 steps before (the
    delay a whole number of steps: no interpolation), and the load cells close the loop with
    the floors' inertia (the partition does not carry it): at zero delay the hybrid floors
    follow the whole nonlinear structure (the reference) within 5 % RMS — what is left is the
    integrator's hold of the measured forces (≈ Δt/2) under the semi-active law."""
    dt = 1.0 / 1024
    r = rehearse("lehigh-3story", duration=4, seed=1,
                 overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 2e3 * dt})
    assert r.status == "completed", r.abort_reason
    for a in ("act1", "act2", "act3"):
        tgt, meas = r.record[f"{a}.target"], r.record[f"{a}.measured"]
        assert np.max(np.abs(meas[2:] - tgt[:-2])) < 1e-9 * np.max(np.abs(tgt)), a
        assert np.max(np.abs(r.record[f"{a}.command"] - meas)) < 1e-12
    assert r.report["limits"]["act1"]["stroke"][0] == pytest.approx(np.max(np.abs(
        r.record["act1.measured"])))
    r0 = rehearse("lehigh-3story", duration=8, seed=1,
                  overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 0.0})
    assert r0.status == "completed", r0.abort_reason
    for i in (1, 2, 3):
        h, ref = r0.record[f"hybrid.floor{i}.disp"], r0.record[f"reference.floor{i}.disp"]
        err = np.sqrt(np.mean((h - ref) ** 2) / np.mean(ref ** 2))
        print(f"lehigh-3story pure-delay 0 ms: floor {i} RMS error against the reference {err:.4f}")
        assert err < 0.05, (i, err)


def test_pure_delay_is_not_commissioning_hardware():
    """Switching the actuators to pure delays reuses the commissioning (its cache key is the
    hardware: the frame, the servo loops), so a bisection does not re-identify the frame."""
    from vlab.labs.lehigh.commissioning import _hardware_items
    pre = get_preset("lehigh-3story")
    a = _hardware_items(*_seed(pre))
    b = _hardware_items(*_seed(pre, {"actuator.model": "pure-delay",
                                                       "actuator.delay_ms": 3.0}))
    assert a == b
    c = _hardware_items(*_seed(pre, {"actuator.stroke": 0.3}))
    assert c != a


# ---------------------------------------------------------------------- the linearisation
def test_damper_equivalent_against_the_post_yield_closed_form():
    """Large strokes (20–50 mm): the damper model's hysteresis is the post-yield branch
    F = c1/(c0 + c1)·(α z_ult sign v + c0 v) (SpencerParameters.high_velocity_force), whose
    equivalent viscous damping is c1/(c0 + c1)·(4 α z_ult/(π ω X) + c0): within 5 % (the
    pre-yield transitions and the accumulator)."""
    from vlab.devices.mr_damper import SpencerParameters
    from vlab.labs.lehigh.planning import damper_equivalent
    pre = get_preset("lehigh-3story")
    lab, p = _seed(pre)
    sp = SpencerParameters()
    for x, f, volts in ((0.02, 1.0, 2.5), (0.02, 1.0, 0.0), (0.05, 0.5, 1.0)):
        k_eq, c_eq = damper_equivalent(lab, p, x, f, volts)
        c0, c1 = sp.c0(volts), sp.c1(volts)
        closed = c1 / (c0 + c1) * (4 * sp.alpha(volts) * sp.z_ultimate / (math.pi * 2 * math.pi * f * x) + c0)
        print(f"MR damper X={1e3 * x:g} mm f={f:g} Hz {volts:g} V: c_eq {c_eq:.4g}, closed form "
              f"{closed:.4g} N·s/m; k_eq {k_eq:.3g} N/m")
        assert c_eq == pytest.approx(closed, rel=0.05)
        # post-yield: little stiffness left against the pre-yield one (≈ 190 MN/m at 2.5 V)
        assert abs(k_eq) < 2.5e6


def test_damper_increment_without_a_slow_stroke_is_the_describing_function():
    """The incremental describing function with no slow stroke is the single-input one at the
    small stroke (within 3 %: the two read the steady state over different windows, 0.8–2.4 s
    and 1.0–1.5 s, and the internal stroke of the damper model still creeps); along an 8 mm
    slow stroke the damper yields through part of the cycle: its incremental stiffness falls
    well below the pre-yield one (≈ 190 MN/m at 2.5 V)."""
    from vlab.labs.lehigh.planning import damper_equivalent, damper_increment
    pre = get_preset("lehigh-3story")
    lab, p = _seed(pre)
    k0, c0 = damper_equivalent(lab, p, 1e-5, 8.0, 2.5)
    k1, c1 = damper_increment(lab, p, 0.0, 1.25, 8.0, 2.5)
    assert k1 == pytest.approx(k0, rel=0.03) and c1 == pytest.approx(c0, rel=0.03)
    k2, _ = damper_increment(lab, p, 8e-3, 1.25, 8.0, 2.5)
    print(f"MR damper at 2.5 V, 8 Hz: pre-yield k {k0 / 1e6:.1f} MN/m, along an 8 mm stroke at "
          f"1.25 Hz {k2 / 1e6:.1f} MN/m")
    assert 0.0 < k2 < 0.5 * k0


def test_integrator_lag_is_the_load_hold():
    """RK4 and the exact integrator hold the load over the step: a lag of Δt/2 at ωΔt ≪ 1
    (0.05 here), within 1 %; the exact integrator with a linear hold has none (< 1 % of Δt/2)."""
    from vlab.labs.lehigh.planning import integrator_lag
    for lab_id, f in (("lehigh-3story", 7.9), ("lehigh-9story", 6.1)):
        pre = get_preset(lab_id)
        half = 0.5 / 1024
        for name, expected in (("rk4", half), ("exact", half), ("exact-linear", 0.0)):
            lag = integrator_lag(*_seed(pre, {"partition.integrator": name}), f)
            assert lag == pytest.approx(expected, abs=0.01 * half), (lab_id, name, lag)


@pytest.mark.parametrize("lab_id", ["lehigh-3story", "lehigh-9story"])
def test_zero_delay_with_linearised_dampers_is_the_whole_structure_with_them(lab_id):
    """det(D_N + Z) = 0 at the roots of the whole structure with each damper a spring and a
    dashpot on its stroke (lab.whole's stroke matrix): the dampers enter Z where they sit."""
    from vlab.labs.lehigh.planning import frame_impedance
    from vlab.stability import _quadratic_eigs
    pre = get_preset(lab_id)
    lab, p = _seed(pre)
    lin = [(1.5e8, 1.2e6), (-3.0e6, 9.0e4)][: lab.n_dampers]
    w = lab.whole(p)
    C, K = w.C.copy(), w.K.copy()
    for j, (k, c) in enumerate(lin):
        e = w.stroke[j]
        K += k * np.outer(e, e)
        C += c * np.outer(e, e)
    roots = _quadratic_eigs(w.M, C, K)
    roots = roots[(np.abs(roots) < 2 * np.pi * 60) & (roots.imag > 0)]
    ma, ca, ka = lab.analytical(p)
    z = frame_impedance(lab, p, lin)(roots)
    for s, zs in zip(roots, z):
        D = ma * s * s + ca * s + ka
        D[:3, :3] += zs
        sv = np.linalg.svd(D, compute_uv=False)
        assert sv[-1] < 1e-8 * sv[0], (s, sv[-1] / sv[0])


#: the held-current prediction against a ground pulse: the default (overdriven clipped-optimal)
#: and passive-off dampers on 3 storeys, passive-off and passive-on on 9 (the default law on both
#: is covered under the law, at the critical mode: test_critical_delay_under_the_law_...)
CASES = [("lehigh-3story", {}), ("lehigh-3story", {"damper.control": "passive-off"}),
         ("lehigh-9story", {"damper.control": "passive-on"}),
         ("lehigh-9story", {"damper.control": "passive-off"})]


@pytest.mark.slow
@pytest.mark.parametrize("lab_id,overrides", CASES,
                         ids=["3story-odcoc", "3story-passive-off", "9story-passive-on",
                              "9story-passive-off"])
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path, lab_id, overrides):
    """The predicted critical delay (dampers linearised at the pulse test's strokes and
    currents, less the integrator's lag) against the delay at which the pure-delay rehearsal
    first goes unstable: six bisection steps in [0.5, 1.5] × the prediction (resolution
    1.6 %), within 10 %. The dampers-removed prediction is printed beside it (the table of the
    closing note): it misses the semi-active damper by more than 10 %."""
    motion = db.pulse(tmp_path / "pulse.csv")
    removed, lin = _predictions(lab_id, motion, overrides)
    tau = 1e3 * lin["critical_delay_s"]
    f_cr = lin["critical_frequency_hz"]
    found, lo, hi = db.bisect(lambda t: _grows(lab_id, motion, overrides, t, f_cr),
                              0.5 * tau, 1.5 * tau)
    tau0 = 1e3 * removed["critical_delay_s"]
    d = lin["dampers"]
    print(f"{lab_id} {overrides or 'default'}: found {found:.3f} ms [{lo:.3f}, {hi:.3f}]; "
          f"predicted, dampers linearised {tau:.3f} ms at {f_cr:.2f} Hz ({100 * (tau / found - 1):+.1f} %; "
          + ", ".join(f"X={1e3 * x['amplitude_m']:.3f} mm k={x['k_eq_n_m'] / 1e6:.1f} MN/m "
                      f"c={x['c_eq_n_s_m'] / 1e6:.3f} MN·s/m" for x in d)
          + f"), dampers removed {tau0:.3f} ms ({100 * (tau0 / found - 1):+.1f} %); integrator lag "
          f"{1e3 * lin['integrator_lag_s']:.3f} ms")
    assert found == pytest.approx(tau, rel=0.10)


@pytest.mark.slow
def test_default_motion_prediction_against_the_interlock():
    """At the default test's amplitude (the damper yielding through its slow ≈ 8 mm stroke,
    where the incremental linearisation gives ≈ 3.9 ms against 3.3 ms at the pulse's 0.1 mm):
    the default motion with pure-delay actuators 10 % under the prediction runs its 10 s, 10 %
    over it the growing oscillation at the crossing trips the frame's drift interlock (at zero
    delay the same test runs through). Within the first 10 s only: over the whole 23 s motion
    the mode, once the ground has calmed, grows already at 3.2 ms — the law's own critical
    delay (:func:`test_whole_default_motion_against_the_law_prediction`)."""
    from vlab.labs.lehigh import planning as pl
    pre = get_preset("lehigh-3story")
    lab, p = _seed(pre)
    r = rehearse("lehigh-3story", duration=pl.LOOP_S, seed=1)
    op = pl.damper_operating_point(lab, r.record, r.report["timing"]["dt_control_s"],
                                   pl.LOOP_SKIP_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tau = 1e3 * pl.predicted_critical_delay(lab, p, op)["critical_delay_s"]
    runs = {}
    for factor in (0.9, 1.1):
        q = rehearse("lehigh-3story", duration=10, seed=1,
                     overrides={"actuator.model": "pure-delay", "actuator.delay_ms": factor * tau})
        runs[factor] = (q.status, q.abort_reason)
    print(f"lehigh-3story default motion: predicted {tau:.3f} ms; {runs}")
    assert 3.0 < tau < 5.0
    assert runs[0.9][0] == "completed", runs
    assert runs[1.1][0] == "aborted" and "drift limit" in runs[1.1][1], runs


# ------------------------------------------------- the semi-active law at the critical mode
#: the burst's peak ground acceleration, g (damper strokes ≈ 0.05–0.3 mm: pre-yield) and cycles
BURST_PGA_G = 0.05
BURST_CYCLES = 4
#: where the band-passed mode's growth rate is measured, s (the burst is over by 0.7 s)
GROWTH_WINDOW_S = (1.5, 4.5)


def _burst(path, f_hz, duration_s=5.0):
    """A Hann-windowed sine burst of ``BURST_CYCLES`` periods at ``f_hz`` from 0.1 s, then rest."""
    t = np.arange(0.0, duration_s + 1e-9, 0.001)
    span = BURST_CYCLES / f_hz
    on = (t >= 0.1) & (t <= 0.1 + span)
    acc = np.where(on, np.sin(np.pi * (t - 0.1) / span) ** 2 * np.sin(2 * np.pi * f_hz * (t - 0.1)),
                   0.0)
    path.write_text("".join(f"{a:.4f},{b:.6f}\n" for a, b in zip(t, acc)))
    return str(path)


def _mode_growth(lab_id, motion, tau_ms, f_cr):
    """The largest growth rate (1/s) of the three floors' motion band-passed at the crossing
    (0.7–1.3 × ``f_cr``) over ``GROWTH_WINDOW_S``; ``inf`` when the test stopped."""
    from scipy import signal
    from vlab.stability import growth_rate
    r = rehearse(lab_id, motion=motion, pga_g=BURST_PGA_G, duration=5, seed=1,
                 overrides={"actuator.model": "pure-delay", "actuator.delay_ms": tau_ms})
    if r.status != "completed":
        return math.inf
    dt = r.report["timing"]["dt_control_s"]
    sos = signal.butter(4, [0.7 * f_cr, 1.3 * f_cr], btype="band", fs=1 / dt, output="sos")
    t = dt * np.arange(len(r.record["act1.measured"]))
    sel = (t >= GROWTH_WINDOW_S[0]) & (t <= GROWTH_WINDOW_S[1])
    return max(growth_rate(t[sel], signal.sosfiltfilt(sos, r.record[f"act{i}.measured"])[sel], 0.2)
               for i in (1, 2, 3))


@pytest.mark.slow
@pytest.mark.parametrize("lab_id", ["lehigh-9story", "lehigh-3story"])
def test_critical_delay_under_the_law_against_bisection_on_the_mode(tmp_path, lab_id):
    """The default (overdriven clipped-optimal) law: the prediction with the dampers described
    under the law at the critical mode (:func:`.law_function.predicted_under_law`) against the
    delay at which the pure-delay rehearsal's critical mode grows once it dominates the motion —
    the test seeded by a sine burst at the predicted crossing frequency, so that the mode drives
    the law from the start (a ground pulse leaves the structure's slow modes driving the law,
    and its switching a noise floor at the crossing on 9 storeys), the growth rate of the
    band-passed floors over 1.5–4.5 s; six bisection steps in [0.5, 1.5] × the prediction,
    within 10 %. The currents-held prediction is printed beside it."""
    from vlab.labs.lehigh import law_function as lf
    pre = get_preset(lab_id)
    lab, p = _seed(pre)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pred = lf.predicted_under_law(lab, p)
    tau, f_cr = 1e3 * pred["critical_delay_s"], pred["critical_frequency_hz"]
    motion = _burst(tmp_path / "burst.csv", f_cr)
    rates = {}

    def unstable(t):
        rates[t] = _mode_growth(lab_id, motion, t, f_cr)
        return rates[t] > 0.0
    found, lo, hi = db.bisect(unstable, 0.5 * tau, 1.5 * tau)
    d = pred["dampers"]
    print(f"{lab_id} default law: found {found:.3f} ms [{lo:.3f}, {hi:.3f}]; predicted under the "
          f"law {tau:.3f} ms at {f_cr:.3f} Hz ({100 * (tau / found - 1):+.1f} %; "
          + ", ".join(f"on {x['on_fraction']:.2f} of the time, {x['switches_per_cycle']:.1f} "
                      f"switches a cycle, k={x['k_eq_n_m'] / 1e6:.1f} MN/m "
                      f"c={x['c_eq_n_s_m'] / 1e6:.3f} MN·s/m" for x in d)
          + "); growth rates " + ", ".join(f"{t:.3f} ms: {g:+.3f}/s" for t, g in sorted(rates.items())))
    assert found == pytest.approx(tau, rel=0.10)


def test_law_describing_function_of_a_held_command_is_the_dampers_own():
    """Under a passive law (the command held) the law's describing function with prescribed
    strokes is the damper's own (:func:`.planning.damper_equivalent`) at the same stroke and
    frequency, within 1 % (the two step the damper differently: 8 substeps of the loop step
    against 256 points a period and 4 substeps; 0.01 % measured); in its bracing the stroke is the bracing DOF
    less the floor below, and the describing function's stiffness stays within 3 % of the
    prescribed one (the bracing's own response at the damper's harmonics is small then)."""
    from vlab.labs.lehigh import law_function as lf
    from vlab.labs.lehigh.planning import critical_delay, damper_equivalent
    pre = get_preset("lehigh-9story")
    lab, p = _seed(pre, {"damper.control": "passive-on"})
    pairs = [damper_equivalent(lab, p, 1e-4, 7.0, 2.5)] * 2
    tau, f = critical_delay(lab, p, pairs)
    x_n, strokes = lf.critical_mode(lab, p, pairs, tau, f)
    assert np.max(np.abs(strokes)) == pytest.approx(1.0)
    free = lf.law_describing_function(lab, p, x_n, strokes, f, tau, pairs, bracing=False)
    braced = lf.law_describing_function(lab, p, x_n, strokes, f, tau, pairs)
    for j, (a, b) in enumerate(zip(free, braced)):
        k0, c0 = damper_equivalent(lab, p, a["stroke_amplitude_m"], f, 2.5)
        print(f"damper{j + 1} passive-on at {f:.2f} Hz, X={1e3 * a['stroke_amplitude_m']:.4f} mm: "
              f"k {a['k_eq_n_m'] / 1e6:.2f} / {b['k_eq_n_m'] / 1e6:.2f} (braced) / "
              f"{k0 / 1e6:.2f} MN/m, c {a['c_eq_n_s_m'] / 1e3:.1f} / {b['c_eq_n_s_m'] / 1e3:.1f} / "
              f"{c0 / 1e3:.1f} kN·s/m")
        assert a["on_fraction"] == 1.0 and a["switches_per_cycle"] == 0.0
        assert a["k_eq_n_m"] == pytest.approx(k0, rel=0.01)
        assert a["c_eq_n_s_m"] == pytest.approx(c0, rel=0.01)
        assert b["k_eq_n_m"] == pytest.approx(a["k_eq_n_m"], rel=0.03)


@pytest.mark.slow
def test_whole_default_motion_against_the_law_prediction():
    """lehigh-3story's whole default motion (23 s, then rest to 30 s) with pure-delay actuators:
    10 % under the prediction under the law (:func:`.law_function.predicted_under_law`, ≈ 3.0
    ms) the motion at the crossing (band-passed 0.7–1.3 × the crossing frequency) decays over
    the last 10 s, 10 % over it it grows (as the ground calms, the critical mode takes over the
    law and grows; the currents-held figure of the same test's rehearsal, ≈ 3.9 ms, does not
    see it)."""
    from scipy import signal
    from vlab.labs.lehigh import law_function as lf
    from vlab.stability import growth_rate
    pre = get_preset("lehigh-3story")
    lab, p = _seed(pre)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pred = lf.predicted_under_law(lab, p)
    tau, f_cr = 1e3 * pred["critical_delay_s"], pred["critical_frequency_hz"]
    rates = {}
    for factor in (0.9, 1.1):
        q = rehearse("lehigh-3story", duration=30, seed=1,
                     overrides={"actuator.model": "pure-delay", "actuator.delay_ms": factor * tau})
        assert q.status == "completed", q.abort_reason
        dt = q.report["timing"]["dt_control_s"]
        x = np.asarray(q.record["act1.measured"])
        t = dt * np.arange(x.size)
        sos = signal.butter(4, [0.7 * f_cr, 1.3 * f_cr], btype="band", fs=1 / dt, output="sos")
        sel = t >= 20.0
        rates[factor] = growth_rate(t[sel], signal.sosfiltfilt(sos, x)[sel], 0.2)
    print(f"lehigh-3story whole default motion: predicted under the law {tau:.3f} ms at "
          f"{f_cr:.2f} Hz; growth over 20-30 s {rates}")
    assert 2.5 < tau < 3.5
    assert rates[0.9] < 0.0 < rates[1.1], rates
