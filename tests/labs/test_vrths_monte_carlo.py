"""``vlab stability vrths-benchmark``'s Monte Carlo loses no draw (issue 30).

A draw that cannot be evaluated is a row with its reason (``monte_carlo.failed``), the summary
is over the others and counts it, and the exit status is as for sweeps (10 + N failed). The
faults are injected into the evaluation of chosen draws (an exception; a process killed
outright); the summaries of the other draws are checked against those same draws evaluated
one by one without a fault.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal

import numpy as np
import pytest

from vlab.cli import main
from vlab.labs import get_preset
from vlab.labs.vrths_benchmark import monte_carlo as mc
from vlab.labs.vrths_benchmark.plant import draw_plant
from vlab.params import ParamSet
from vlab.planning import stability_lab, summarise_samples

LAB = "vrths-benchmark"
N = 30
FAULTY = (3, 17)        # both in the first chunk of 25 draws: its other draws must survive


def _draws(n: int, seed: int = 0, overrides=None):
    """The draws of ``stability`` in order (the same generator, the same seed)."""
    p = ParamSet(get_preset(LAB).params, overrides or {})
    rng = np.random.default_rng([seed, 1])
    return p, [draw_plant(p, rng) for _ in range(n)]


@pytest.fixture
def faulty(monkeypatch):
    """The draws FAULTY of an N-draw run raise; the others are evaluated as usual."""
    _, draws = _draws(N)
    bad = {i: draws[i] for i in FAULTY}
    real = mc._draw_figures

    def figures(lab, p, compensator, d, mode, model):
        for i, b in bad.items():
            if d == b:
                raise ValueError(f"injected fault in draw {i}")
        return real(lab, p, compensator, d, mode, model)
    monkeypatch.setattr(mc, "_draw_figures", figures)
    return draws


def test_a_failed_draw_is_a_row_and_the_summary_is_over_the_others(faulty):
    res = stability_lab(LAB, compensator="none", n_samples=N)
    m = res["monte_carlo"]
    assert m["n_samples"] == N and m["n_failed"] == len(FAULTY)
    assert m["failed"] == [{"draw": i, "reason": f"ValueError: injected fault in draw {i}"}
                           for i in FAULTY]
    # the same draws, evaluated one by one without a fault
    p, draws = _draws(N)
    good = [i for i in range(N) if i not in FAULTY]
    lab = get_preset(LAB).kind
    rows = np.array([mc._draw_figures(lab, p, None, draws[i], "plant", None) for i in good])
    assert m["critical_delay_ms"] == summarise_samples(1e3 * rows[:, 0])
    assert m["critical_delay_ms"]["n_finite"] == N - len(FAULTY)
    assert m["expected_delay_ms"] == summarise_samples(1e3 * rows[:, 2])
    assert m["probability_unstable"] == pytest.approx(np.mean(rows[:, 2] >= rows[:, 0]))


def test_the_command_lists_the_failed_draws_and_exits_10_plus_n(faulty, capsys):
    assert main(["stability", LAB, "--compensator", "none", "--samples", str(N)]) == 12
    out, err = capsys.readouterr()
    assert f"Monte Carlo ({N} draws, 2 failed)" in out
    for i in FAULTY:
        assert f"draw {i} failed: ValueError: injected fault in draw {i}" in out
    assert "Traceback" not in out + err
    assert main(["stability", LAB, "--compensator", "none", "--samples", str(N), "--json"]) == 12
    got = json.loads(capsys.readouterr().out)
    assert [r["draw"] for r in got["monte_carlo"]["failed"]] == list(FAULTY)


def test_a_draw_with_no_critical_delay_is_stable_not_a_failure():
    """A very soft drawn specimen has no crossing (τ_cr = ∞, no critical frequency).

    With ``uncertainty.ke_std`` 50 MN/m some draws clamp k_e to 1 N/m: before, the expected
    delay at the (missing) critical frequency raised and the whole study ended in a traceback.
    """
    over = {"uncertainty.ke_std": 5e7}
    p, draws = _draws(50, overrides=over)
    soft = sum(d.k_e <= 1.0 for d in draws)
    res = stability_lab(LAB, compensator="none", n_samples=50, overrides=over)
    m = res["monte_carlo"]
    assert m["n_failed"] == 0 and soft > 0
    assert m["critical_delay_ms"]["n_finite"] <= 50 - soft
    assert m["n_expected"] == 50 and 0.0 <= m["probability_unstable"] <= 1.0


@pytest.mark.slow
@pytest.mark.skipif(multiprocessing.get_start_method() != "fork",
                    reason="the injected fault reaches the worker processes by fork")
def test_a_draw_whose_process_dies_twice_is_a_row(monkeypatch):
    """Default compensator: the expected delays are time-domain runs in local processes.

    The process evaluating draw 1 is killed outright (SIGKILL) each time: that draw is a row
    'WorkerDied', the three others are evaluated.
    """
    _, draws = _draws(4)
    real = mc._draw_figures

    def figures(lab, p, compensator, d, mode, model):
        if d == draws[1]:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(lab, p, compensator, d, mode, model)
    monkeypatch.setattr(mc, "_draw_figures", figures)
    res = stability_lab(LAB, n_samples=4)
    m = res["monte_carlo"]
    assert m["n_failed"] == 1 and m["failed"][0]["draw"] == 1
    assert m["failed"][0]["reason"].startswith("WorkerDied: "), m["failed"][0]
    assert "SIGKILL" in m["failed"][0]["reason"]
    assert m["critical_delay_ms"]["n_finite"] == 3 and m["n_expected"] == 3
