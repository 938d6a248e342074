"""The Python API: labs, parameters, user controllers, and parity with the CLI."""

import json
import subprocess
import sys

import control as ct
import numpy as np
import pytest

import vlab


def test_load_lab_validates_parameters_like_set():
    with pytest.raises(vlab.InputError, match="unknown parameter 'table.nope'"):
        vlab.load_lab("jhu-4story", {"table.nope": 1})
    with pytest.raises(vlab.InputError, match="table.kp='fast'"):
        vlab.load_lab("jhu-4story", {"table.kp": "fast"})
    lab = vlab.load_lab("jhu-4story", {"loop.rate_hz": 2048})
    assert lab.params["loop.rate_hz"] == 2048.0
    assert lab.describe()["table.piston_area"]["unit"] == "m²"


def test_result_exposes_report_metrics_and_histories():
    lab = vlab.load_lab("jhu-4story")
    r = lab.rehearse(duration=2, seed=1, ideal=True)
    assert r.status == "completed" and r.abort_reason is None
    # the timing block is consistent (its speed is no test's business: benchmarks/)
    t = r.timing
    assert t["simulated_s"] == pytest.approx(2.0, abs=t["dt_control_s"])
    assert t["dt_control_s"] == pytest.approx(1 / lab.params["loop.rate_hz"])
    assert t["real_time_factor"] == pytest.approx(t["simulated_s"] / t["wall_s"])
    assert set(r.tracking) == {"table", "force"}
    h = r.histories
    assert h["time"].shape == h["hybrid.floor4.abs_acc"].shape == (2000,)
    with pytest.raises(AttributeError, match="report keys"):
        r.no_such_metric


def test_python_control_models_are_accepted():
    # a unit gain (continuous) and a discrete unit gain at the loop rate are "no compensation"
    lab = vlab.load_lab("jhu-4story")
    base = lab.rehearse(duration=2, seed=1, compensator="none")
    for sys_ in (ct.tf([1.0], [1.0]), ct.ss([], [], [], [[1.0, 0.0]]), ct.tf([1.0], [1.0], 1e-3)):
        r = lab.rehearse(duration=2, seed=1, compensator=sys_)
        np.testing.assert_allclose(r.record["force.command"], base.record["force.command"], atol=1e-9)
    with pytest.raises(vlab.InputError, match="1 or 2 inputs"):
        lab.rehearse(duration=1, compensator=ct.tf([[[1]], [[1]]], [[[1]], [[1]]]))


@pytest.mark.parametrize("bad, message", [
    (lambda t, x, m: np.array([x, x]), "returned shape (2,)"),
    (lambda t, x, m: float("nan") if t > 0.2 else x, "returned nan"),
    (lambda t, x, m: 1 / 0 if t > 0.3 else x, "raised ZeroDivisionError"),
])
def test_faulty_user_controllers_stop_the_run_naming_them(bad, message):
    class Faulty:
        name = "faulty-one"

        def step(self, t, target, measured):
            return bad(t, target, measured)
    r = vlab.load_lab("jhu-4story").rehearse(duration=1, seed=1, compensator=Faulty())
    assert r.status == "aborted"
    assert "controller 'faulty-one' on channel 'force'" in r.abort_reason
    assert message in r.abort_reason and "at t=" in r.abort_reason


def test_a_controller_that_overruns_the_budget_is_stopped():
    import time

    class Slow:
        def step(self, t, target, measured):
            time.sleep(0.002)
            return target
    r = vlab.load_lab("jhu-4story").rehearse(duration=1, seed=1, compensator=Slow())
    assert r.status == "aborted" and "overran the real-time budget" in r.abort_reason


def test_unknown_channel_is_a_clear_error():
    with pytest.raises(vlab.InputError, match="channel 'floor' of jhu-4story takes no compensator"):
        vlab.rehearse("jhu-4story", duration=1, compensator={"floor": "none"})


def _strip(report):
    report = dict(report)
    for key in ("timing", "command", "versions"):   # the CLI records its command line too
        report.pop(key, None)
    return report


def test_api_and_cli_give_identical_reports(tmp_path):
    args = ["--duration", "3", "--seed", "5", "--set", "loop.rate_hz=2048", "--pga", "0.15"]
    p = subprocess.run([sys.executable, "-m", "vlab", "rehearse", "jhu-4story", *args, "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    cli = json.loads((tmp_path / "report.json").read_text())
    api = vlab.load_lab("jhu-4story", {"loop.rate_hz": "2048"}).rehearse(duration=3, seed=5, pga_g=0.15)
    from vlab.report import _jsonable
    assert _strip(cli) == _strip(json.loads(json.dumps(_jsonable(api.report))))
