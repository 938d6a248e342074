"""ub-3story before lab time (vlab.labs.ub_3story.planning): the plan's demands against the
rehearsal, the virtual RTHS with the real table, actuator and their interlocks.

Tolerance 5 % on the governing limit's peak: the plan assumes ideal tracking; the rehearsal's
table and actuator track within a few tenths of a millimetre of a ~45 mm stroke.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.demand_plan import format_plan, plan
from vlab.rehearsal import rehearse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import bisection as db  # noqa: E402

DURATION = 8.0


def _compare(overrides):
    r = plan("ub-3story", duration=DURATION, stability=False, overrides=overrides)
    gov = r["governing"]
    channel, kind = gov.rsplit(".", 1)
    if kind == "oil_flow":       # the rehearsal reports no flow: its velocity (A·|v| over the
        kind = "velocity"        # valve's headroom, which is ≈ 1 at these forces)
        gov = f"{channel}.velocity"
    reh = rehearse("ub-3story", duration=DURATION, seed=1, overrides=overrides)
    assert reh.status == "completed", reh.abort_reason
    measured = reh.report["limits"][channel][kind][0]
    predicted = r["demands"][gov][0]
    print(f"ub-3story {overrides}: {gov} predicted {predicted:.5g}, rehearsed {measured:.5g}")
    assert predicted == pytest.approx(measured, rel=0.05)
    # both strokes too (velocities and forces: the rehearsal's include the loops' ripple above
    # the structure's band — the actuator's velocity up to 12 % in case 5 — within capacity)
    for name in ("table.stroke", "actuator.stroke"):
        ch, k = name.split(".")
        m = reh.report["limits"][ch][k][0]
        if m > 1e-3 * r["demands"][name][1]:
            assert r["demands"][name][0] == pytest.approx(m, rel=0.05), name
    return r


def test_plan_default_split_matches_the_rehearsal():
    r = _compare(None)
    assert r["governing"] == "actuator.stroke" and r["search"]["nonlinear"] is False
    text = format_plan(r)
    assert "◀ governs" in text and "assumes" in text and "ideal tracking" in text


@pytest.mark.slow
def test_plan_dynamic_substructure_case_matches_the_rehearsal():
    """Case 5 of the seed (α_l = 1, α_p = 0: the table reproduces floor 1, the actuator the
    top force)."""
    _compare({"partition.alpha_m": 0.0, "partition.alpha_l": 1.0, "partition.alpha_p": 0.0})


# ----------------------------------------------------------------------------- identify
@pytest.fixture(scope="module")
def identified():
    """ub-3story's ``identify`` of the preset (the 24 s commissioning run: ≈ 3 s)."""
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    from vlab.labs.ub_3story.planning import identify
    ub3 = get_preset("ub-3story")
    return identify(ub3.kind, ParamSet(ub3.params))


def test_identify_actuator_against_the_rigs_linearisation(identified):
    """The actuator's loop (series-spring force control, the default) and the couplings
    against the loading system's own linearisation, planning.rig_frf: the specimen file on its
    slide joints (platform and rollers, the built floor and its columns, the ram on the series
    spring), both oil columns, both valves with their orifices about the spool and load
    statistics the identification's own references give (spool RMS 0.051 / 0.072), the
    table's PID servo with its feed-forward and ΔP feedback, the series-spring loop with its
    filters, hold and sample. Over 0.5–10 Hz, the band the lab uses (its modes 2.2, 6.3,
    9.1 Hz; the 2 s segments' lines from 0.98 Hz): actuator.target → actuator.force within
    10 % / 5° (measured 2.1 % / 1.3°, both at the resonance near 5 Hz where the segments'
    resolution tells); the table's displacement too (0.4 % / 0.06°), its acceleration from
    1.5 Hz as the loop-model test says (8.5 % / 2.1°: the accelerometer's noise at 2 Hz). The couplings as MIMO identification is judged: on the plant scaled by the
    excitation (1 mm, 20 N RMS), each off-diagonal error within 0.1 × the geometric mean of
    the two diagonal terms (measured: load cell ← table 0.045, table LVDT ← actuator 0.002).
    The actuator's own closed_loop_tf (a still specimen) misses by 9.6 % / 2.1° at 5.4 Hz:
    the specimen's motion, which the series spring lets through as ``k_s (x_p/x_c − 1) x_s``."""
    from vlab.labs import get_preset
    from vlab.labs.ub_3story import planning as ub_planning
    from vlab.params import ParamSet
    p = ParamSet(get_preset("ub-3story").params)
    pairs = identified["pairs"]
    f = pairs["table.target->table.disp"].freq_hz
    sel = (f >= 0.5) & (f <= 10.0)
    ff = f[sel]
    op = {}
    model = ub_planning.rig_frf(get_preset("ub-3story").kind, p, ff, op)
    worst = {}
    for pair, (j, i), lo in (("actuator.target->actuator.force", (1, 1), 0.5),
                             ("table.target->table.disp", (0, 0), 0.5),
                             ("table.target->table.acc", (2, 0), 1.5)):
        keep = ff >= lo
        r = pairs[pair].H[sel][keep] / model[keep, j, i]
        worst[pair] = (float(np.max(np.abs(np.abs(r) - 1))),
                       float(np.max(np.abs(np.angle(r, deg=True)))))
    rms = ub_planning.IDENT_RMS
    ref = np.sqrt(np.abs(model[:, 0, 0]) * np.abs(model[:, 1, 1]))
    cross = {"table.target->actuator.force": float(np.max(
                 np.abs(pairs["table.target->actuator.force"].H[sel] - model[:, 1, 0])
                 * rms[0] / rms[1] / ref)),
             "actuator.target->table.disp": float(np.max(
                 np.abs(pairs["actuator.target->table.disp"].H[sel] - model[:, 0, 1])
                 * rms[1] / rms[0] / ref))}
    print(f"ub-3story identification vs rig_frf 0.5-10 Hz: {worst}, cross terms {cross}, "
          f"operating point {op}")
    for pair, (mag, ph) in worst.items():
        assert mag < 0.10 and ph < 5.0, (pair, mag, ph)
    for pair, e in cross.items():
        assert e < 0.10, (pair, e)


def test_identify_table_against_its_loop_model(tmp_path, identified):
    """The measured table loop (specimen on, actuator excited at once) against the table's own
    linearisation, table_closed_loop_tf (kinematic piston, spool lag, feed-forward): within
    10 % / 5° over 0.5–10 Hz — the band the lab uses, its three modes 2.2, 6.3, 9.1 Hz. The
    acceleration (model × s²) from 1.5 Hz: below, the accelerometer's 0.02 m/s² noise is not
    small against a 1 mm RMS motion's acceleration (coherence < 0.99)."""
    import csv
    import json

    import numpy as np

    from vlab import identification as ident
    from vlab.labs import get_preset
    from vlab.labs import ub_3story as ub
    from vlab.params import ParamSet
    from vlab.planning import identify_lab
    p = ParamSet(get_preset("ub-3story").params)
    res = identified
    model = ub.table_closed_loop_tf(get_preset("ub-3story").kind, p)
    worst = {}
    for pair, lo, power in (("table.target->table.disp", 0.5, 0),
                            ("table.target->table.acc", 1.5, 2)):
        frf = res["pairs"][pair]
        sel = (frf.freq_hz >= lo) & (frf.freq_hz <= 10.0)
        f = frf.freq_hz[sel]
        m = ident._evaluate(model, f) * (2j * np.pi * f) ** power
        ratio = frf.H[sel] / m
        worst[pair] = (float(np.max(np.abs(np.abs(ratio) - 1))),
                       float(np.max(np.abs(np.degrees(np.angle(ratio))))))
        assert worst[pair][0] < 0.10 and worst[pair][1] < 5.0, (pair, worst[pair])
    print("ub-3story table identification, worst |mag err|, |phase err| deg:", worst)
    # the actuator's force barely moves the table (coupling through the specimen)
    cross = res["pairs"]["actuator.target->table.disp"]
    assert np.max(np.abs(cross.H[(cross.freq_hz >= 0.5) & (cross.freq_hz <= 10)])) < 1e-5
    out = identify_lab("ub-3story", tmp_path)
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 3 * 6 and "table.target->table.acc.coherence" in header
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["fit_error_pct"] < 5.0 and "specimen on" in doc["assumptions"]
    assert (tmp_path / "bode.png").stat().st_size > 10_000


# ---------------------------------------------------------------------------- stability
def test_zero_delay_loop_is_the_whole_structure():
    """D_p(s) − L(s) = 0 has the whole shear building's roots (the formulation is exact)."""
    import numpy as np

    from vlab.labs import get_preset
    from vlab.labs.ub_3story.planning import _Rigs, specimen_load
    from vlab.params import ParamSet
    from vlab.stability import _quadratic_eigs
    for case in ({}, {"partition.alpha_m": 0.77, "partition.alpha_l": 0.0,
                      "partition.alpha_p": 0.0},
                 {"partition.alpha_l": 1.0, "partition.alpha_p": 1.0}):
        p = ParamSet(get_preset("ub-3story").params, case)
        lab = get_preset("ub-3story").kind
        load = specimen_load(lab, p)
        m_b, k2, c2 = _Rigs(lab).storey(p)
        w = lab.whole_structure(p)
        roots = _quadratic_eigs(w.M, w.C, w.K)
        res = np.abs(m_b * roots ** 2 + c2 * roots + k2 - load(roots)) / k2
        assert np.max(res) < 1e-9, (case, res)


def test_stability_states_its_figures_and_assumptions():
    from vlab.planning import stability_lab
    s = stability_lab("ub-3story")
    assert 5.0 < s["critical_delay_ms"] < 20.0 and s["stable"] is True
    assert s["margin_ms"] == pytest.approx(s["critical_delay_ms"] - s["expected_delay_ms"])
    assert "pure delay" in s["assumptions"] and s["splitting"]["alpha_l"] == 0.5
    # a common delay: alpha_l and alpha_p do not move it, alpha_m does (seed case 1: 0.77)
    other = stability_lab("ub-3story", overrides={"partition.alpha_l": 1.0, "partition.alpha_p": 0.0})
    assert other["critical_delay_ms"] == pytest.approx(s["critical_delay_ms"], rel=1e-9)
    by = s["critical_delay_by_alpha_m_ms"]
    assert by["0"] == pytest.approx(s["critical_delay_ms"], rel=1e-9) and by["0.77"] > 3 * by["0"]


def _grows(motion, overrides, tau_ms, f_cr_hz, actuator_extra_ms=0.0):
    """Whether the storey's drift near the crossing frequency grows after the pulse, with a
    pure-delay loading system of ``tau_ms`` (the actuator ``actuator_extra_ms`` later; the full
    simulation: the unified partition, its extrapolations and integrators, MuJoCo's storey)."""
    r = rehearse("ub-3story", motion=motion, pga_g=0.05, duration=5, seed=1,
                 overrides={**overrides, "table.model": "pure-delay",
                            "actuator.model": "pure-delay", "table.delay_ms": tau_ms,
                            "actuator.delay_ms": tau_ms + actuator_extra_ms})
    if r.status != "completed":
        return True
    return db.grows_near(r.record["interface.drift"], r.report["timing"]["dt_control_s"], f_cr_hz)


@pytest.mark.slow
@pytest.mark.parametrize("case", [{}, {"partition.alpha_m": 0.77, "partition.alpha_l": 0.0, "partition.alpha_p": 0.0}],
                         ids=["default-split", "seed-case-1"])
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path, case):
    """Predicted critical delay against the delay at which the rehearsal with a pure-delay
    loading system first goes unstable: six bisection steps in [0.5, 1.5] × the prediction
    (resolution 1.6 %), within 10 % (the loop's discrete time — 1 kHz, extrapolated shear,
    explicit integration — against the continuous-time prediction)."""
    from vlab.planning import stability_lab
    s = stability_lab("ub-3story", overrides=case)
    tau, f_cr = s["critical_delay_ms"], s["critical_frequency_hz"]
    motion = db.pulse(tmp_path / "pulse.csv")
    found, lo, hi = db.bisect(lambda t: _grows(motion, case, t, f_cr), 0.5 * tau, 1.5 * tau)
    print(f"ub-3story {case or 'default'}: critical delay predicted {tau:.3f} ms "
          f"({f_cr:.2f} Hz), found {found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)


# ------------------------------------------------------- the splitting factors, two delays
def test_two_delay_criterion_with_equal_delays_is_the_phase_crossover():
    """The argument-principle count (critical_delay_scale) with the same delay on both channels
    finds the SISO phase crossover's critical delay (an independent method on the same loop,
    vlab.stability.critical_delay_interface): within 0.2 % (the κ bisection's tolerance 0.1 %
    and the 8000-point grid)."""
    import warnings

    from vlab.labs import get_preset
    from vlab.labs.ub_3story.planning import _Rigs, critical_delay_scale, specimen_load
    from vlab.params import ParamSet
    from vlab.planning import stability_lab
    from vlab.stability import critical_delay_interface
    for case in ({}, {"partition.alpha_m": 0.77, "partition.alpha_l": 0.0, "partition.alpha_p": 0.0},
                 {"partition.alpha_l": 1.0, "partition.alpha_p": 0.0}):
        lab = get_preset("ub-3story").kind
        p = ParamSet(get_preset("ub-3story").params, case)
        m_b, k2, c2 = _Rigs(lab).storey(p)
        L = specimen_load(lab, p)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tau, f_cr = critical_delay_interface([[m_b]], [[c2]], [[k2]], 0,
                                                 lambda s: -L(s))
        kappa, f = critical_delay_scale(lab, p, 1e-3, 1e-3)
        assert kappa == pytest.approx(1e3 * tau, rel=2e-3), case
        assert f == pytest.approx(f_cr, rel=0.02), case
    # the output: stable at the identified delays, the split's factor the grid's entry
    s = stability_lab("ub-3story")
    ident = s["identified_delays"]
    assert ident["critical_scale"] > 1.0 and ident["actuator_ms"] > ident["table_ms"]
    row = [r for r in s["splitting_region"]["grid"]
           if (r["alpha_m"], r["alpha_l"], r["alpha_p"]) == (0.0, 0.5, 0.5)]
    assert row[0]["critical_scale"] == pytest.approx(ident["critical_scale"], rel=1e-9)
    assert "stable at the identified delays" in s["splitting_region"]["summary"]
    assert ident["critical_actuator_delay_ms"] > s["critical_delay_ms"]      # cf. a common delay


def test_splitting_region_moves_with_every_factor():
    """With different table and actuator delays α_l and α_p move the critical factor too (with
    one common delay only α_m did): the grid's factors spread over more than 2× at α_m = 0."""
    from vlab.labs import get_preset
    from vlab.labs import ub_3story as ub
    from vlab.labs.ub_3story.planning import format_splitting_region, splitting_region
    from vlab.params import ParamSet
    lab = get_preset("ub-3story").kind
    p = ParamSet(get_preset("ub-3story").params)
    tau_t, tau_a = ub.channel_delays(lab, p)
    region = splitting_region(lab, p, tau_t, tau_a, alpha_m=(0.0,))
    k = {(r["alpha_l"], r["alpha_p"]): r["critical_scale"] for r in region}
    assert len(k) == 25 and all(r["stable"] for r in region)
    assert k[(0.0, 1.0)] > 1.2 * k[(0.0, 0.0)] and k[(1.0, 0.0)] > 1.2 * k[(0.0, 0.0)]
    assert max(k.values()) > 2 * min(k.values())
    text = format_splitting_region(region)
    print(text)
    assert "alpha_m = 0" in text and len(text.splitlines()) == 7


@pytest.mark.slow
@pytest.mark.parametrize("case", [{}, {"partition.alpha_m": 0.0, "partition.alpha_l": 1.0, "partition.alpha_p": 0.0}],
                         ids=["default-split", "seed-case-5"])
def test_two_delay_boundary_against_bisection_on_the_full_simulation(tmp_path, case):
    """A point of the boundary with the identified delays' ratio (the table's ≈ 0.19 ms, the
    actuator's ≈ 1.27 ms): the factor κ on both at which the rehearsal with pure-delay table
    and actuator of those delays first goes unstable, six bisection steps in [0.5, 1.5] × the
    prediction, within 10 % (the discrete loop against the continuous-time prediction)."""
    from vlab.labs import get_preset
    from vlab.labs import ub_3story as ub
    from vlab.labs.ub_3story.planning import critical_delay_scale
    from vlab.params import ParamSet
    lab = get_preset("ub-3story").kind
    p = ParamSet(get_preset("ub-3story").params, case)
    tau_t, tau_a = (1e3 * t for t in ub.channel_delays(lab, p))
    kappa, f_cr = critical_delay_scale(lab, p, 1e-3 * tau_t, 1e-3 * tau_a)
    motion = db.pulse(tmp_path / "pulse.csv")
    found, lo, hi = db.bisect(
        lambda k: _grows(motion, case, k * tau_t, f_cr, k * (tau_a - tau_t)), 0.5 * kappa, 1.5 * kappa)
    print(f"ub-3story {case or 'default'}: two delays (table {tau_t:.3f}, actuator {tau_a:.3f} ms): "
          f"critical factor predicted {kappa:.3f} ({kappa * tau_t:.3f} / {kappa * tau_a:.3f} ms, "
          f"{f_cr:.2f} Hz), found {found:.3f} [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(kappa, rel=0.10)


def test_pure_delay_loading_delays_table_and_actuator_separately():
    """``table.delay_ms`` / ``actuator.delay_ms`` of the pure-delay loading system: the table
    applies its target of 2 steps before, the actuator its target of 5 (whole steps: no
    interpolation)."""
    r = rehearse("ub-3story", duration=2, seed=1,
                 overrides={"table.model": "pure-delay", "actuator.model": "pure-delay",
                            "table.delay_ms": 2.0, "actuator.delay_ms": 5.0})
    assert r.status == "completed", r.abort_reason
    for ch, k in (("table", 2), ("actuator", 5)):
        tgt, cmd = r.record[f"{ch}.target"], r.record[f"{ch}.command"]
        assert np.max(np.abs(cmd[k:] - tgt[:-k])) < 1e-9 * np.max(np.abs(tgt)), ch
        assert np.max(np.abs(cmd[k + 1:] - tgt[:-k - 1])) > 1e-3 * np.max(np.abs(tgt)), ch
