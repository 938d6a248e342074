"""The Lehigh labs' compiled steps against their plain loop (tests/compiled_harness.py).

Each rehearsal commissions its lab once per test process (identification,
regulator design: some 15 s, shared by the tests of one case), hence ``slow``.
"""

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.jit import ENABLED

pytestmark = [pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)"),
              pytest.mark.slow]


def test_default_nine_storey_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, "lehigh-9story", seed=1, duration=1.0)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1024
    assert compiled.status == plain.status == "completed"
    assert np.max(np.abs(plain.record["damper1.command_v"])) > 0     # the law switched the damper
    assert_same_run(compiled, plain)


def test_an_interlock_stops_both_at_the_same_step_with_the_same_reason(monkeypatch):
    compiled, plain = run_both(monkeypatch, "lehigh-3story", seed=1, duration=2.0,
                               overrides={"limits.drift": 5e-4})
    assert plain.status == "aborted" and "drift limit 0.0005 m exceeded" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@pytest.mark.parametrize("law", ["clipped-optimal", "passive-on"])
def test_the_other_damper_laws_compiled_equal_plain(monkeypatch, law):
    compiled, plain = run_both(monkeypatch, "lehigh-3story", seed=2, duration=0.5,
                               overrides={"damper.control": law})
    assert_same_run(compiled, plain)


def test_the_ideal_loading_system_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, "lehigh-3story", seed=1, duration=0.5, ideal=True)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n
    assert_same_run(compiled, plain)


def test_siso_compensators_run_in_the_compiled_block(monkeypatch):
    """Three ``polynomial`` compensators called from the block: every step compiled, the plain run."""
    compiled, plain = run_both(monkeypatch, "lehigh-3story", seed=1, duration=0.3,
                               compensator="polynomial")
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


def test_a_users_mimo_controller_runs_in_the_compiled_block(monkeypatch):
    """The example's plain-Python MIMO controller, called on the block's arrays."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
    try:
        from lehigh_mimo_controller import ModelInverseMimo
    finally:
        sys.path.pop(0)
    compiled, plain = run_both(monkeypatch, "lehigh-3story", seed=1, duration=0.5,
                               compensator=ModelInverseMimo())
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)
