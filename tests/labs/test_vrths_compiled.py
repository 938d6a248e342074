"""vrths-benchmark's compiled steps (the displacement kind's block, ``vlab/labs/displacement/compiled.py``) against its plain loop.

The default rehearsal (ATS, central difference, servo-hydraulic actuator), a run
stopped by a capacity interlock and one stopped by the instability monitor:
every report number, history sample and joint position equal to 1e-9 relative
whether the steps run as compiled blocks or one by one through the Python
methods (tests/compiled_harness.py). The lab's kernels themselves are also run
compiled and interpreted (``py_func``) on the same inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab import jit
from vlab.controllers.ats import AdaptiveTimeSeries, ats_step
from vlab.controllers.base import PlantModel
from vlab.controllers.kernel import KernelController, kernel
from vlab.labs.displacement.servo import benchmark_valve_rate, servo_row, servo_step
from vlab.rehearsal import rehearse

LAB = "vrths-benchmark"
needs_numba = pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or VLAB_JIT=0")


@needs_numba
def test_default_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=1.0)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 4096
    assert compiled.status == plain.status == "completed"
    assert_same_run(compiled, plain)


@needs_numba
def test_stroke_interlock_stops_both_paths_at_the_same_step(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=1.2,
                               overrides={"actuator.stroke": 0.0005})
    assert compiled.status == plain.status == "aborted"
    assert compiled.abort_reason == plain.abort_reason
    assert compiled.abort_reason.startswith("actuator 'actuator' stroke limit 0.0005 m exceeded")
    assert 0 < compiled.record.n < 4915                     # stopped before the end
    # the last recorded stroke is the one beyond the limit (the interlock sees the step recorded)
    assert abs(compiled.record["actuator.stroke"][-1]) > 0.0005
    assert np.max(np.abs(compiled.record["actuator.stroke"][:-1])) <= 0.0005
    assert_same_run(compiled, plain)


@needs_numba
def test_instability_monitor_stops_both_paths_at_the_same_step(monkeypatch):
    ov = {"interlock.energy_ratio": 0.001, "interlock.hold_s": 0.01,
          "interlock.energy_floor": 1e-6}
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.5, overrides=ov)
    assert compiled.status == plain.status == "aborted"
    assert compiled.abort_reason == plain.abort_reason
    assert compiled.abort_reason.startswith("instability")
    assert_same_run(compiled, plain)


@needs_numba
def test_a_fault_switches_to_plain_steps_with_the_state_the_blocks_left(monkeypatch):
    """Compiled blocks up to the fault's step, then plain steps on the same arrays: same run."""
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.6,
                               faults=["sensor-dropout@0.3"])
    assert compiled.report["timing"]["compiled_steps"] == round(0.3 * 4096)
    assert compiled.status == plain.status == "aborted" and "watchdog" in compiled.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@needs_numba
def test_orifice_law_and_another_integrator_compiled_equal_plain(monkeypatch):
    ov = {"servo.flow_law": "orifice", "partition.integrator": "cr"}
    compiled, plain = run_both(monkeypatch, LAB, seed=2, duration=0.4, overrides=ov)
    assert_same_run(compiled, plain)


class Lead:
    """A first-order lead in plain Python, as a user writes one (``--compensator mod:Lead``)."""

    def reset(self, plant):
        self.dt, self.tau, self.prev, self.rate = plant.dt, plant.delay_s, 0.0, 0.0

    def step(self, t, target, measured):
        self.rate = 0.9 * self.rate + 0.1 * (target - self.prev) / self.dt
        self.prev = target
        return target + self.tau * self.rate


@kernel
def lead_kernel(state, t, target, measured):
    """Lead's arithmetic as a vlab kernel: state = [dt, tau, previous target, rate]."""
    state[3] = 0.9 * state[3] + 0.1 * (target - state[2]) / state[0]
    state[2] = target
    return target + state[1] * state[3]


class KernelLead(KernelController):
    """:class:`Lead` written as a kernel controller: runs compiled, no Python in the step."""

    kernel = lead_kernel

    def reset(self, plant):
        self.state = np.array([plant.dt, plant.delay_s, 0.0, 0.0])


@kernel
def blows_up(state, t, target, measured):
    return target if t < 0.1 else math.nan


class BlowsUp(KernelController):
    kernel = blows_up


class FailsAt:
    """A user controller that raises after 0.2 s."""

    def step(self, t, target, measured):
        if t > 0.2:
            raise ValueError("gain table ran out")
        return target


@needs_numba
@pytest.mark.parametrize("compensator", ["model-based", "polynomial", "none"])
def test_compensators_without_a_kernel_run_in_the_compiled_block(monkeypatch, compensator):
    """Called from the block (object mode): every step compiled, the plain loop's run."""
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.3, compensator=compensator)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


@needs_numba
def test_a_user_python_controller_runs_in_the_compiled_block(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.5, compensator=Lead())
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 2048
    assert compiled.status == plain.status == "completed"
    assert_same_run(compiled, plain)


@needs_numba
def test_a_kernel_controller_runs_compiled_and_equals_its_python_twin(monkeypatch):
    """The kernel on its state array, compiled and from Python; and the same as plain-Python Lead."""
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.5, compensator=KernelLead())
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 2048
    assert_same_run(compiled, plain)
    python = rehearse(LAB, seed=1, duration=0.5, compensator=Lead())
    assert_same_run(compiled, python)


@needs_numba
def test_a_kernel_that_answers_nan_is_stopped_and_named(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.3, compensator=BlowsUp())
    assert compiled.status == plain.status == "aborted"
    assert compiled.abort_reason == plain.abort_reason
    assert "BlowsUp" in compiled.abort_reason and "returned nan" in compiled.abort_reason
    assert_same_run(compiled, plain)


@needs_numba
def test_a_user_controller_that_raises_stops_both_paths_alike(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.5, compensator=FailsAt())
    assert compiled.status == plain.status == "aborted"
    assert compiled.abort_reason == plain.abort_reason
    assert "FailsAt" in compiled.abort_reason and "gain table ran out" in compiled.abort_reason
    assert compiled.record.n == plain.record.n == math.floor(0.2 * 4096)
    assert_same_run(compiled, plain)


@needs_numba
def test_the_pure_delay_actuator_and_ideal_run_every_step_compiled():
    """The kind's prescribed block (tests/labs/test_displacement_compiled.py compares it with the plain loop)."""
    r = rehearse(LAB, seed=1, duration=0.1, compensator="none",
                 overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 1.0})
    assert r.report["timing"]["compiled_steps"] == r.record.n == 409 and r.status == "completed"
    r = rehearse(LAB, seed=1, duration=0.1, ideal=True)
    assert r.report["timing"]["compiled_steps"] == r.record.n == 409 and r.status == "completed"


@needs_numba
def test_ats_kernel_compiled_equals_plain_python():
    """ATS on a 30-sample pure delay: the compiled and the interpreted kernel adapt alike."""
    dt, delay = 1 / 4096, 30
    outs, comps = [], []
    for kernel in (ats_step, ats_step.py_func):
        comp = AdaptiveTimeSeries()
        comp.reset(PlantModel(dt=dt))
        hist = np.zeros(3000 + delay)
        out = np.zeros(3000)
        for k in range(3000):
            t = (k + 1) * dt
            target = 2e-3 * math.sin(2 * math.pi * 1.3 * t) + 1e-3 * math.sin(2 * math.pi * 4.1 * t)
            out[k] = hist[k + delay] = kernel(comp.kernel, target, hist[k])
        outs.append(out)
        comps.append(comp)
    assert comps[0].updates == comps[1].updates > 100
    assert comps[0].a1 == pytest.approx(delay * dt, rel=0.05)     # it identified the delay
    assert np.allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12 * np.max(np.abs(outs[1])))


@needs_numba
def test_servo_controller_quantises_half_steps_to_even_like_python_round():
    """The D/A rounds u/q = k + ½ to the even k, as the plain ``q·round(u/q)`` did."""
    valve = (np.array([1.0, 0.0, 0.0, 1.0, 0.1, 0.0, 0.5, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0]), np.zeros(2))
    row = servo_row("benchmark", 1.0, 1.0, 3.0, 0.5)    # K_p, gain, u_max V, D/A step V
    for kernel in (servo_step, servo_step.py_func):
        for x_c, want in ((0.25, 0.0), (0.75, 1.0), (-0.25, 0.0), (-0.75, -1.0), (1.25, 1.0),
                          (9.0, 3.0)):       # 3.0: the D/A range
            u, _rate = kernel(row, (valve[0], np.zeros(2)), x_c, 0.0, 0.0)
            assert u == want == 0.5 * round(min(x_c, 3.0) / 0.5)
            assert math.copysign(1.0, u) == math.copysign(1.0, want)   # no −0.0
    c = np.array([0.9, 1e-4, -50.0, 0.8, 1e-3, 2.0, 0.95, 5e-5, 5e-4, 0.5, 1e-7, 1e-4, 1.0])
    for u, f in ((1.0, 2000.0), (-2.0, 8000.0), (0.5, -12000.0)):
        a, b = (c, np.array([0.2, -3.0])), (c, np.array([0.2, -3.0]))
        assert benchmark_valve_rate(a, u, f) == benchmark_valve_rate.py_func(b, u, f)
        assert np.array_equal(a[1], b[1])


@needs_numba
def test_a_keyboard_interrupt_inside_a_called_compensator_propagates(monkeypatch):
    """A Ctrl-C raised while the block calls Python (a signal handler's) leaves the run as it would the plain loop."""

    class CtrlC:
        def step(self, t, target, measured):
            if t > 0.05:
                raise KeyboardInterrupt
            return target

    for compiled in (True, False):
        with monkeypatch.context() as m:
            import vlab.hybrid.loop as loop
            m.setattr(loop, "COMPILED_STEPS", compiled)
            with pytest.raises(KeyboardInterrupt):
                rehearse(LAB, seed=1, duration=0.2, compensator=CtrlC())


@needs_numba
def test_every_compensator_vrths_accepts_runs_every_step_in_the_kinds_block(monkeypatch):
    """The displacement kind's compiled block runs each of the lab's compensators for every step,
    and equals the plain loop."""
    from vlab.labs import get_preset
    names = list(get_preset(LAB).compensators)
    assert len(names) == 8
    for name in names:
        compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.1, compensator=name)
        assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 409, name
        assert plain.report["timing"]["compiled_steps"] == 0
        assert_same_run(compiled, plain)


def test_the_served_sites_trial_path_runs_the_kinds_loading_in_plain_steps():
    """``vlab serve``: the partition is the client's trial path, not the kind's; the block declines."""
    from vlab.serve.site import ExperimentalSite
    site = ExperimentalSite(LAB, None, None, False, None, 1.0, "nominal", None, None)
    dt = 1 / 1024
    for k in range(1, 101):
        site.trial(np.array([1e-4 * math.sin(2 * math.pi * 2 * k * dt)]), k * dt)
        site.force()
        site.commit()
    assert not site.stopped and site.n_done == 400
    assert site.test.compiled_steps == 0
    xm = site.record.data[:400, site.record.col("actuator.measured")]
    assert np.max(np.abs(xm)) > 5e-5                          # the actuator followed the trials
