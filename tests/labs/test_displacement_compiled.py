"""The displacement kind's compiled steps (``vlab/labs/displacement/compiled.py``) against its plain loop.

Lab files with one channel (examples/two_storey_frame) and two
(examples/two_actuator_frame): every report number, history sample and joint
position equal to 1e-9 relative whether the steps run as compiled blocks or
one by one through the Python methods (tests/compiled_harness.py), with the
lab's default compensators, with ``none`` (the command is the target, no call
out of the block), with a user's Python MIMO controller, and for a run stopped
by an interlock or by a controller that raises.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.jit import ENABLED

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ONE = str(EXAMPLES / "two_storey_frame" / "two_storey_frame.toml")
TWO = str(EXAMPLES / "two_actuator_frame" / "two_actuator_frame.toml")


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
