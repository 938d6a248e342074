"""The displacement kind's compiled steps (``vlab/labs/displacement/compiled.py``) against its plain loop.

Lab files with one channel (examples/two_storey_frame) and two
(examples/two_actuator_frame): every report number, history sample and joint
position equal to 1e-9 relative whether the steps run as compiled blocks or
one by one through the Python methods (tests/compiled_harness.py), with the
lab's default compensators, with ``none`` (the command is the target, no call
out of the block), with a user's Python MIMO controller, and for a run stopped
by an interlock or by a controller that raises. The ideal loading system
(``--ideal``) and the pure-delay one (``actuator.model = pure-delay``:
:class:`~vlab.labs.displacement.loading.PrescribedLoading`, its block
``vlab/labs/displacement/prescribed_compiled.py``) of those two files and of
vrths-benchmark (a matrix substructure) likewise, every step compiled; the
pure delay also with a user's MIMO controller and stopped by its stroke check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both, switch_to_plain_at
from vlab.jit import ENABLED

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ONE = str(EXAMPLES / "two_storey_frame" / "two_storey_frame.toml")
TWO = str(EXAMPLES / "two_actuator_frame" / "two_actuator_frame.toml")
VRTHS = "vrths-benchmark"


class ScaledTargets:
    """A user's MIMO controller in plain Python: the targets, scaled by 1.01."""

    channels = ("act1", "act2")

    def step(self, t, targets, measured):
        return 1.01 * targets


class FailsAt:
    """A user's SISO controller that raises after 0.1 s."""

    def step(self, t, target, measured):
        if t > 0.1:
            raise RuntimeError("lost its table")
        return target


@pytest.mark.parametrize("lab", [ONE, TWO], ids=["one-channel", "two-channel"])
@pytest.mark.parametrize("compensator", [None, "none"], ids=["default", "none"])
def test_compiled_equals_plain(monkeypatch, lab, compensator):
    kwargs = {} if compensator is None else {"compensator": compensator}
    compiled, plain = run_both(monkeypatch, lab, seed=1, duration=0.5, **kwargs)
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    measured = next(c for c in plain.record.columns if c.endswith(".measured"))
    assert np.max(np.abs(plain.record[measured])) > 0                 # the actuator moved
    assert_same_run(compiled, plain)


def test_a_users_mimo_controller_runs_in_the_compiled_block(monkeypatch):
    compiled, plain = run_both(monkeypatch, TWO, seed=2, duration=0.4, compensator=ScaledTargets())
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


def test_a_controller_that_raises_stops_both_paths_alike(monkeypatch):
    compiled, plain = run_both(monkeypatch, ONE, seed=1, duration=0.4, compensator=FailsAt())
    assert compiled.status == plain.status == "aborted"
    assert compiled.abort_reason == plain.abort_reason and "lost its table" in plain.abort_reason
    assert_same_run(compiled, plain)


def test_an_interlock_stops_both_at_the_same_step(monkeypatch):
    compiled, plain = run_both(monkeypatch, TWO, seed=1, duration=1.0,
                               overrides={"actuator.stroke": 2e-4})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


def _all_compiled(compiled, plain) -> None:
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


@pytest.mark.parametrize("lab", [ONE, TWO, VRTHS], ids=["one-channel", "two-channel", "vrths"])
def test_ideal_compiled_equals_plain(monkeypatch, lab):
    compiled, plain = run_both(monkeypatch, lab, seed=1, duration=0.5, ideal=True)
    assert compiled.status == plain.status == "completed"
    force = next(c for c in plain.record.columns if c.endswith(".force_measured"))
    assert np.max(np.abs(plain.record[force])) > 0                   # the specimen was loaded
    _all_compiled(compiled, plain)


# a fraction of a step, several steps; vrths with no compensator (its default ATS on the
# pure delay runs away, and the delay estimate of that run is a tie the rounding decides)
PURE_DELAY = [(ONE, 8.0, None), (TWO, 1.0, None), (TWO, 0.3, None), (VRTHS, 1.0, "none")]


@pytest.mark.parametrize("lab, delay_ms, compensator", PURE_DELAY,
                         ids=["one-channel", "two-channel", "two-channel-subsample", "vrths"])
def test_pure_delay_compiled_equals_plain(monkeypatch, lab, delay_ms, compensator):
    kwargs = {} if compensator is None else {"compensator": compensator}
    compiled, plain = run_both(monkeypatch, lab, seed=1, duration=0.5,
                               overrides={"actuator.model": "pure-delay",
                                          "actuator.delay_ms": delay_ms}, **kwargs)
    assert compiled.status == plain.status == "completed"
    measured = next(c for c in plain.record.columns if c.endswith(".measured"))
    assert np.max(np.abs(plain.record[measured])) > 0
    _all_compiled(compiled, plain)


def test_pure_delay_with_a_users_mimo_controller(monkeypatch):
    compiled, plain = run_both(monkeypatch, TWO, seed=2, duration=0.4, compensator=ScaledTargets(),
                               overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 1.0})
    _all_compiled(compiled, plain)


def test_pure_delay_stroke_stops_both_at_the_same_step(monkeypatch):
    compiled, plain = run_both(monkeypatch, TWO, seed=1, duration=1.0,
                               overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 1.0,
                                          "actuator.stroke": 2e-4})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    _all_compiled(compiled, plain)


@pytest.mark.parametrize("lab, delay_ms", [(ONE, 2.6), (TWO, 0.3)], ids=["one-channel", "two-channel"])
def test_plain_steps_take_over_the_state_a_pure_delay_block_left(monkeypatch, lab, delay_ms):
    """Blocks to step 300, then the plain steps (the commands' history, the steps pushed, MuJoCo's time)."""
    ov = {"actuator.model": "pure-delay", "actuator.delay_ms": delay_ms}
    with monkeypatch.context() as m:
        switch_to_plain_at(m, 300)
        compiled, plain = run_both(m, lab, seed=1, duration=0.5, overrides=ov)
    assert compiled.report["timing"]["compiled_steps"] == 300 and compiled.record.n == 500
    assert_same_run(compiled, plain)
