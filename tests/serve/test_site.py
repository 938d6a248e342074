"""The experimental site's interval handling, checked against closed forms (no sockets)."""

import math

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.labs import get_preset
from vlab.labs import vrths_benchmark as vb
from vlab.params import ParamSet
from vlab.serve.interface import describe_keys
from vlab.serve.site import ExperimentalSite


@pytest.fixture(scope="module")
def plant():
    return vb.nominal_plant(ParamSet(get_preset("vrths-benchmark").params, None))


def _site(**kw):
    return ExperimentalSite("vrths-benchmark", ideal=True, max_duration_s=2.0, **kw)


def test_ideal_force_on_a_quadratic_path_is_the_specimens_closed_form(plant):
    # client step 1 ms, lab loop 1/4096 s: 4.096 loop steps per interval (not a whole number)
    site = _site()
    A, dt_c, dt = 3.0, 1e-3, site.dt
    for k in range(1, 60):
        t = k * dt_c
        site.trial(np.array([A * t * t]), t)
        f = site.force()[0]
        if k >= 3:   # from the third interval on the path is the motion's own quadratic
            ts = round(t / dt) * dt          # the interval ends on the loop step nearest t
            exact = plant.k_e * A * ts * ts + plant.c_e * 2 * A * ts + plant.m_e * 2 * A
            assert f == pytest.approx(exact, rel=1e-6), k
        site.trial(np.array([A * t * t]), t)     # the same trial again: a correction
        site.commit()
    assert site.n_done == round(59 * dt_c / dt)
    assert site.intervals == 59 and site.corrections == 59


def test_a_correction_after_the_interval_ran_starts_the_next_one_and_nothing_reverts():
    site = _site()
    site.trial(np.array([1e-3]), 1e-3)
    site.force()
    rows_before = site.record.data[: site.n_done].copy()
    n1 = site.n_done
    site.trial(np.array([2e-3]), 1e-3)          # same time: corrects, physical state kept
    assert site.n_done == n1 and site.corrections == 1
    site.trial(np.array([2e-3]), 2e-3)
    site.commit()
    np.testing.assert_array_equal(site.record.data[:n1], rows_before)
    first = site.record.data[n1, site.record.col("trial.floor1.disp")]
    # the next interval's path starts at the corrected trial (2 mm), not the first (1 mm)
    assert abs(first - 2e-3) < abs(first - 1e-3)


def test_a_correction_before_the_interval_ran_replaces_its_end():
    site = _site()
    t = 4 * site.dt
    site.trial(np.array([5e-3]), t)
    site.trial(np.array([1e-3]), t)
    site.commit()
    assert site.n_done == 4
    assert site.record.data[3, site.record.col("trial.floor1.disp")] == pytest.approx(1e-3)


def test_a_trial_earlier_than_the_last_stops_the_test():
    site = _site()
    site.trial(np.array([1e-4]), 2e-3)
    site.commit()
    site.trial(np.array([1e-4]), 1e-3)
    assert site.stopped and "cannot revert" in site.abort_reason
    r = site.finish("completed").report
    assert r["status"] == "aborted"


def test_non_finite_trial_and_a_time_past_the_capacity_stop_the_test():
    site = _site()
    site.trial(np.array([math.nan]), 1e-3)
    assert site.stopped and "non-finite" in site.abort_reason
    site = _site()
    site.trial(np.array([0.0]), 10.0)
    site.force()
    assert site.stopped and "longest test" in site.abort_reason


def test_an_interlock_stops_the_site_and_holds_the_force():
    site = _site(overrides={"actuator.stroke": 0.001})
    for k in range(1, 40):
        site.trial(np.array([1e-4 * k]), 1e-3 * k)
        f = site.force().copy()
        site.commit()
        if site.stopped:
            break
    assert "stroke" in site.abort_reason
    site.trial(np.array([0.0]), 1.0)          # ignored once stopped
    np.testing.assert_array_equal(site.force(), f)
    rep = site.finish("completed").report
    assert rep["status"] == "aborted" and "stroke" in rep["abort_reason"]


def test_labs_that_cannot_be_served_say_why():
    for lab in ("berkeley-insulator", "jhu-4story", "ub-3story"):     # the shake-table kind's
        with pytest.raises(InputError, match="shake table moves the specimen's base"):
            ExperimentalSite(lab)
    with pytest.raises(InputError, match="passive-on"):
        ExperimentalSite("lehigh-3story", ideal=True)


def test_describe_keys_split_the_benchmark_structure_exactly():
    p = ParamSet(get_preset("vrths-benchmark").params, None)
    d = describe_keys(get_preset("vrths-benchmark"))
    assert d["interface"] == ["floor1"]
    sub, spec = d["substructure"], d["specimen"]
    whole = vb.whole_structure(p)
    for key, full in (("mass", whole.M), ("damping", whole.C), ("stiffness", whole.K)):
        total = np.array(sub[key])
        total[0, 0] += spec[key][0][0]
        np.testing.assert_allclose(total, full, rtol=1e-12, atol=1e-9)
    assert sub["ground_influence"] == [1.0, 1.0, 1.0]


def _implicit_step(site, x_last, x_final, t, iterates=()):
    """One implicit step as OpenSees sends it: predictor, force, iterates, final trial, commit."""
    answers = []
    site.trial(np.array([x_last]), t)           # the predictor: last committed displacement
    answers.append(site.force()[0])
    for x in iterates:
        site.trial(np.array([x]), t)
        answers.append(site.force()[0])
    site.trial(np.array([x_final]), t)
    n_before = site.n_done
    site.commit()
    return answers, n_before


def test_implicit_client_moves_once_per_step_toward_the_final_trial(plant):
    # Newmark-like sequence on x(t) = A t²: the predictor repeats the last committed
    # displacement, one iterate is off by δ, the final trial is the motion's
    site = _site()
    A, dt_c, delta = 3.0, 1.0 / 1024, 1e-4
    col = site.record.col("trial.floor1.disp")
    x_last = 0.0
    for k in range(1, 40):
        t = k * dt_c
        x = A * t * t
        f_m = site.path.force[0]
        answers, n_before = _implicit_step(site, x_last, x, t, iterates=(x + delta,))
        if k >= 2:      # step 1 is explicit until its trial is corrected
            # nothing ran for the force requests; each was f_m + k_e (trial − x_m)
            assert n_before == round((k - 1) * dt_c / site.dt)
            if k >= 3:                 # x_m = x_last (step 1 ran toward its predictor, 0)
                assert answers[0] == pytest.approx(f_m, rel=1e-12, abs=1e-9)
            assert answers[1] - answers[0] == pytest.approx(site.stiffness[0, 0] * (x + delta - x_last),
                                                        rel=1e-9)
            # the interval ran at commit and ended on the final trial, not the predictor
            assert site.record.data[site.n_done - 1, col] == pytest.approx(x, rel=1e-12)
        x_last = x
    assert site.implicit and site.implicit_from_step == 1
    assert site.n_done == round(39 * dt_c / site.dt) and site.intervals == 39
    # the path never went toward a predictor or an iterate: it is the motion's quadratic
    # (from the third interval on: the first two start from rest / the recognised step)
    tt = site.dt * np.arange(1, site.n_done + 1)
    got = site.record.data[: site.n_done, col]
    keep = tt > 3 * dt_c
    np.testing.assert_allclose(got[keep], A * tt[keep] ** 2, rtol=1e-9)
    r = site.finish("completed").report
    assert r["client"]["integrator"] == "implicit" and r["client"]["steps"] == 39
    assert r["client"]["tangent_answers"] == 2 * 39 - 1   # step 1's first request ran


def test_an_explicit_client_repeating_its_trial_stays_explicit():
    site = _site()
    for k in range(1, 10):
        t = k * 1e-3
        site.trial(np.array([1e-4 * k]), t)
        n0 = site.n_done
        site.force()
        assert site.n_done > n0               # the interval ran at the force request
        site.trial(np.array([1e-4 * k]), t)   # repeated, as NewmarkExplicit and AlphaOS do
        site.commit()
    assert not site.implicit and site.tangent_answers == 0
    assert site.finish("completed").report["client"]["integrator"] == "explicit"


SHORT_MOTION = "synthetic:clough-penzien?duration=1&omega_g=15.6&zeta_g=0.6&seed=3"


def test_stiffness_identified_by_default_nominal_on_request_and_stated(plant):
    site = _site()
    assert site.stiffness[0, 0] == pytest.approx(plant.k_e, rel=1e-3)     # the probe's fit
    r = site.finish("completed").report["interface"]
    assert r["stiffness_source"].startswith("identified") and r["stiffness_probe"]["fit_r2"][0] > 0.999
    site = _site(stiffness="nominal")
    assert site.stiffness[0, 0] == plant.k_e and site.probe is None
    assert "nominal" in site.finish("completed").report["interface"]["stiffness_source"]
    with pytest.raises(InputError, match="--stiffness 'measured'"):
        _site(stiffness="measured")


def test_the_motion_is_on_the_clients_clock_and_may_not_be_shorter_than_the_test():
    site = ExperimentalSite("vrths-benchmark", ideal=True, max_duration_s=None,
                            stiffness="nominal", motion=SHORT_MOTION, pga_g=0.2)
    assert site.n_max * site.dt == pytest.approx(1.0)        # built for the motion's length
    assert np.max(np.abs(site._ground)) == pytest.approx(0.2 * 9.80665, rel=1e-3)
    r = site.finish("completed").report
    assert r["motion"]["name"] == SHORT_MOTION and r["motion"]["pga_g"] == pytest.approx(0.2)
    site.trial(np.array([0.0]), 1.5)
    site.commit()
    assert site.stopped and "past the end of --motion" in site.abort_reason
    with pytest.raises(InputError, match="shorter than the test"):
        ExperimentalSite("vrths-benchmark", ideal=True, max_duration_s=5.0, motion=SHORT_MOTION)
    with pytest.raises(InputError, match="without --motion"):
        ExperimentalSite("vrths-benchmark", ideal=True, pga_g=0.2)


def test_damper_laws_needing_absolute_accelerations_need_the_motion_and_every_floor():
    sets = {"damper.control": "clipped-optimal"}
    with pytest.raises(InputError, match="--motion"):
        ExperimentalSite("lehigh-3story", sets, ideal=True)
    with pytest.raises(InputError, match="floor4, .*stay in the client"):
        ExperimentalSite("lehigh-9story", sets, ideal=True, motion=SHORT_MOTION)
