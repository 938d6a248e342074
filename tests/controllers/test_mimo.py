"""The MIMO controller protocol, the guard, python-control MIMO models and controllers by import path."""

import subprocess
import sys
import textwrap

import control as ct
import numpy as np
import pytest

from vlab.controllers.base import PlantModel
from vlab.controllers.mimo import (GuardedMimoController, LinearMimoController, MimoOnOneChannel,
                                   MimoPlantModel, as_mimo_controller, is_mimo)
from vlab.controllers.user import ControllerError, as_compensator, load_controller
from vlab.errors import InputError

CH = ("a", "b", "c")


class Gain:
    channels = CH

    def __init__(self, k=2.0):
        self.k = k

    def step(self, t, targets, measured):
        return self.k * targets


def plant(dt=1e-3):
    return MimoPlantModel(dt=dt, channels=CH)


def test_is_mimo_needs_a_tuple_of_names():
    assert is_mimo(Gain())
    assert not is_mimo(object())
    bad = Gain()
    bad.channels = ["a", "b"]          # a list is not the protocol
    assert not is_mimo(bad)


def test_guard_passes_copies_and_returns_checked_commands():
    g = as_mimo_controller(Gain(), CH)
    assert isinstance(g, GuardedMimoController) and g.name == "Gain"
    g.reset(plant())
    targets = np.array([1.0, 2.0, 3.0])
    out = g.step(0.0, targets, np.zeros(3))
    np.testing.assert_array_equal(out, [2.0, 4.0, 6.0])
    assert targets.tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("answer, message", [
    (lambda t, m: t[:2], r"returned shape \(2,\); expected shape \(3,\)"),
    (lambda t, m: np.full(3, np.nan), r"returned \[nan, nan, nan\]"),
    (lambda t, m: "abc", r"returned str; expected an array of shape \(3,\)"),
    (lambda t, m: 1 / 0, r"raised ZeroDivisionError"),
])
def test_guard_names_controller_channels_time_and_fault(answer, message):
    class Bad:
        channels = CH

        def step(self, t, targets, measured):
            return answer(targets, measured)

    g = as_mimo_controller(Bad(), CH)
    g.reset(plant())
    with pytest.raises(ControllerError, match=r"controller 'Bad' on channels a, b, c " + message):
        g.step(1.25, np.ones(3), np.zeros(3))
    with pytest.raises(ControllerError, match=r"at t=1\.250 s"):
        g.step(1.25, np.ones(3), np.zeros(3))


def test_guard_stops_a_controller_that_overruns_the_loop_budget():
    class Slow(Gain):
        def step(self, t, targets, measured):
            import time
            time.sleep(2e-3)
            return targets

    g = as_mimo_controller(Slow(), CH)
    g.reset(plant(dt=1e-3))
    with pytest.raises(ControllerError, match="overran the real-time budget"):
        for k in range(10):
            g.step(k * 1e-3, np.ones(3), np.zeros(3))


def test_channels_must_be_the_labs():
    class Other(Gain):
        channels = ("a", "x")

    with pytest.raises(InputError, match=r"each of the lab's channels a, b, c"):
        as_mimo_controller(Other(), CH)
    with pytest.raises(InputError, match="drives all of a, b, c"):
        as_compensator(Other(), "c", {}, CH)


def test_linear_mimo_controller_is_the_discretised_model():
    # u = D r + C x, a static 3x3 gain plus one first-order lag on channel a's measurement
    d = np.array([[1.0, 0.1, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -1.0]])
    sys_static = ct.ss([], [], [], d)
    c = LinearMimoController(sys_static, CH)
    c.reset(plant())
    np.testing.assert_allclose(c.step(0.0, np.array([1.0, 1.0, 1.0]), np.zeros(3)), d @ np.ones(3))
    # 6 inputs (targets, measured): integrator on a's tracking error, discretised by Tustin
    dt = 1e-3
    integ = ct.ss([[0.0]], [[1.0, 0, 0, -1.0, 0, 0]], [[1.0], [0.0], [0.0]],
                  np.hstack([np.eye(3), np.zeros((3, 3))]))
    c = LinearMimoController(integ, CH)
    c.reset(plant(dt))
    y = [c.step(k * dt, np.array([1.0, 0.0, 0.0]), np.zeros(3))[0] for k in range(1001)]
    # direct term 1, plus the trapezoidal integral of a unit step from t = 0 (the input before
    # it taken as 0): k·dt + dt/2 at sample k
    assert y[-1] == pytest.approx(1.0 + 1000 * dt + dt / 2, rel=1e-9)
    with pytest.raises(InputError, match="must have 3 outputs and 3 or 6 inputs"):
        LinearMimoController(ct.ss([], [], [], np.eye(2)), CH)


def test_a_python_control_mimo_model_is_a_mimo_controller_only_where_the_lab_has_mimo():
    m = ct.ss([], [], [], np.eye(3))
    ctl = as_compensator(m, "c", {}, CH)
    assert isinstance(ctl, LinearMimoController) and ctl.channels == CH
    with pytest.raises(InputError, match="drives its channels one at a time"):
        as_compensator(m, "force", {}, ())


def test_a_one_channel_mimo_controller_drives_a_siso_channel():
    class Half:
        channels = ("force",)

        def reset(self, plant):
            self.plant = plant

        def step(self, t, targets, measured):
            return 0.5 * targets

    inner = Half()
    c = as_compensator(inner, "force", {}, ())
    assert isinstance(c, MimoOnOneChannel)
    c.reset(PlantModel(dt=1e-3, tf=ct.tf([1.0], [0.01, 1.0]), delay_s=0.01))
    assert inner.plant.channels == ("force",)
    assert inner.plant.ss.input_labels == ["force_command"]
    assert inner.plant.ss.output_labels == ["force_measured"]
    assert inner.plant.delay_s.tolist() == [0.01]
    assert c.step(0.0, 4.0, 0.0) == 2.0
    with pytest.raises(InputError, match=r"here it may drive \('table',\)"):
        as_compensator(Half(), "table", {}, ())


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "my_controllers.py").write_text(textwrap.dedent("""
        class Lead:
            name = "my-lead"
            def reset(self, plant):
                self.tau = plant.delay_s
                self.dt = plant.dt
                self.prev = None
            def step(self, t, target, measured):
                prev = target if self.prev is None else self.prev
                self.prev = target
                return target + self.tau * (target - prev) / self.dt

        class NeedsArgs:
            def __init__(self, gain):
                self.gain = gain

        INSTANCE = Lead()
    """))
    (tmp_path / "broken_controllers.py").write_text("import not_a_module_anywhere\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_load_controller_by_import_path(user_module):
    c = load_controller("my_controllers:Lead")
    assert type(c).__name__ == "Lead"
    assert load_controller("my_controllers:INSTANCE") is sys.modules["my_controllers"].INSTANCE
    g = as_compensator("my_controllers:Lead", "actuator", {"none": object})
    assert g.name == "my-lead"


@pytest.mark.parametrize("spec, message", [
    ("broken_controllers:Lead", r"module 'broken_controllers' does not import \(ModuleNotFoundError"),
    ("no_such_module_xyz:Lead", r"module 'no_such_module_xyz' does not import"),
    ("my_controllers:Missing", r"'my_controllers' has no 'Missing'"),
    ("my_controllers:NeedsArgs", r"NeedsArgs\(\) could not be created without arguments"),
    (":Lead", r"expected MODULE:NAME"),
])
def test_bad_import_paths_are_input_errors(user_module, spec, message):
    with pytest.raises(InputError, match=message):
        load_controller(spec)


@pytest.mark.slow
def test_cli_rehearses_a_users_controller_by_import_path(user_module, tmp_path):
    import json
    import os
    env = dict(os.environ, PYTHONPATH=str(user_module))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "vlab", "rehearse", "vrths-benchmark", "--compensator",
                        "my_controllers:Lead", "--duration", "2", "--seed", "1", "--out", str(out)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["compensator"] == "my-lead"
    assert report["status"] == "completed"
    p = subprocess.run([sys.executable, "-m", "vlab", "rehearse", "vrths-benchmark", "--compensator",
                        "broken_controllers:Lead", "--duration", "1"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not import" in lines[0] and "Traceback" not in p.stderr
