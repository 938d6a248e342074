"""jhu-4story's compiled steps against its plain loop (tests/compiled_harness.py)."""

import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.jit import ENABLED

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")


def test_default_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, "jhu-4story", seed=3, duration=1.5)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1500
    assert_same_run(compiled, plain)


def test_without_decoupling_and_without_compensation(monkeypatch):
    compiled, plain = run_both(monkeypatch, "jhu-4story", seed=3, duration=0.5, compensator="none",
                               overrides={"force.decoupling": False})
    assert_same_run(compiled, plain)


def test_an_interlock_stops_both_at_the_same_step_with_the_same_reason(monkeypatch):
    compiled, plain = run_both(monkeypatch, "jhu-4story", seed=3, duration=3.0,
                               overrides={"table.stroke": 0.002})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


class _Gain:
    """A user's controller: plain Python, one call per step."""

    def step(self, t, target, measured):
        return 1.02 * target


def test_a_users_controller_runs_in_the_compiled_block(monkeypatch):
    """Called from the block through object mode: every step compiled, the plain loop's run."""
    compiled, plain = run_both(monkeypatch, "jhu-4story", seed=3, duration=0.3,
                               compensator=_Gain())
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


def test_the_pid_table_and_manual_tvc_compiled_equal_plain(monkeypatch):
    """Both table controllers (table.control) run in the block: the default TVC above, PID here."""
    for overrides in ({"table.control": "pid"},
                      {"table.tvc_tuning": "manual"}):
        compiled, plain = run_both(monkeypatch, "jhu-4story", seed=3, duration=0.5,
                                   overrides=overrides)
        assert compiled.report["timing"]["compiled_steps"] == compiled.record.n
        assert_same_run(compiled, plain)
