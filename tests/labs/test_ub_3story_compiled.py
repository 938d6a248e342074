"""ub-3story's compiled steps against its plain loop (tests/compiled_harness.py)."""

import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.jit import ENABLED
from vlab.rehearsal import rehearse

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")


def test_default_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=1.0)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1000
    assert_same_run(compiled, plain)


def test_partition_options_compiled_equal_plain(monkeypatch):
    # a condensed three-storey top driven by the floor's acceleration, the measured virtual
    # inertia of a mass-split case, order-1 extrapolation and another integrator: the
    # partition's kernel covers every option
    overrides = {"structure.top_storeys": 3, "structure.top_model": "guyan",
                 "structure.top_reduced_dofs": 2, "unified.top_coupling": "acceleration",
                 "unified.virtual_inertia": "measured", "unified.force_extrapolation": 1,
                 "unified.history_window": 4, "substructure.integrator": "cr",
                 "alpha_m": 0.3, "alpha_l": 1.0, "alpha_p": 0.0}
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.5,
                               overrides=overrides)
    assert compiled.report["timing"]["compiled_steps"] == 500
    assert_same_run(compiled, plain)


def test_an_interlock_stops_both_at_the_same_step_with_the_same_reason(monkeypatch):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=3.0,
                               overrides={"table.stroke": 0.002})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


def test_configurations_without_kernels_run_the_plain_loop():
    for kwargs in ({"compensator": "smith"}, {"overrides": {"actuator.control": "force"}},
                   {"ideal": True}):
        r = rehearse("ub-3story", seed=3, duration=0.2, **kwargs)
        assert r.report["timing"]["compiled_steps"] == 0, kwargs
