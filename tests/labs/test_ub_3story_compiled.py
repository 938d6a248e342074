"""ub-3story's compiled steps against its plain loop (tests/compiled_harness.py)."""

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.controllers.effective_force import EffectiveForceControl, effective_force_step
from vlab.controllers.series_spring import SeriesSpringForceControl, series_spring_step
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.unified import (LoadSplit, UnifiedPartition, partition_shear_building, reduce_top,
                                 unified_commit, unified_propose, unified_record)
from vlab.jit import ENABLED
from vlab.labs import get_preset
from vlab.labs.shake_table.specimen import actuator_specs
from vlab.loading.table_actuator import TableFeedforward
from vlab.loading.table_actuator_kernels import table_feedforward_step
from vlab.params import ParamSet
from vlab.record import Record
from vlab.rehearsal import rehearse

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")


def test_default_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=1.0)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1000
    assert_same_run(compiled, plain)


def test_partition_options_compiled_equal_plain(monkeypatch, tmp_path):
    # a condensed three-storey top driven by the floor's acceleration, the measured virtual
    # inertia of a mass-split case, order-1 extrapolation and another integrator: the
    # partition's kernel covers every option
    from ub_variants import lab_with_top
    overrides = {"partition.top_model": "guyan",
                 "partition.top_reduced_dofs": 2, "partition.top_coupling": "acceleration",
                 "partition.virtual_inertia": "measured", "partition.force_extrapolation": 1,
                 "partition.history_window": 4, "partition.integrator": "cr",
                 "partition.alpha_m": 0.3, "partition.alpha_l": 1.0, "partition.alpha_p": 0.0}
    compiled, plain = run_both(monkeypatch, lab_with_top(tmp_path, 3), seed=3, duration=0.5,
                               overrides=overrides)
    assert compiled.report["timing"]["compiled_steps"] == 500
    assert_same_run(compiled, plain)


def test_an_interlock_stops_both_at_the_same_step_with_the_same_reason(monkeypatch):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=3.0,
                               overrides={"table.stroke": 0.002})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@pytest.mark.parametrize("control", ["effective-force", "force"])
def test_force_inner_loops_compiled_equal_plain(monkeypatch, control):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.4,
                               overrides={"actuator.control": control})
    assert compiled.report["timing"]["compiled_steps"] == 400
    assert_same_run(compiled, plain)


def test_a_compensator_without_a_kernel_runs_in_the_compiled_block(monkeypatch):
    """``smith`` called from the block through object mode: every step compiled, the plain run."""
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.3, compensator="smith")
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)


def test_the_ideal_loading_system_runs_compiled(monkeypatch):
    """The ideal loading system (vlab.loading.table_actuator's) compiled equals its plain loop."""
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.2, ideal=True)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 200
    assert_same_run(compiled, plain)


def test_the_pure_delay_loading_system_runs_compiled(monkeypatch):
    """Different table and actuator delays, fractional steps: compiled equals plain."""
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.3, overrides={
        "table.model": "pure-delay", "actuator.model": "pure-delay", "table.delay_ms": 2.3,
        "actuator.delay_ms": 3.7})
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 300
    assert_same_run(compiled, plain)


def _close(a, b):
    return np.allclose(a, b, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("coupling", ["displacement", "acceleration"])
def test_partition_kernels_compiled_equal_their_python_source(coupling):
    # the kernels' interpreted source (``py_func``) and their compiled code on the same
    # history of synthetic measurements: the same targets, records and integrator states
    parts = partition_shear_building([50.0] * 4, [5e4] * 4, [350.0] * 4, 2)
    n_steps, dt = 60, 1e-3
    rng = np.random.default_rng(5)
    a_g, u_g = rng.normal(size=n_steps + 1), 1e-3 * rng.normal(size=n_steps + 1)
    meas = rng.normal(size=(n_steps, 3)) * [1.0, 50.0, 1e-3]
    runs = []
    for kernels in ((unified_propose, unified_commit, unified_record),
                    (unified_propose.py_func, unified_commit.py_func, unified_record.py_func)):
        top = reduce_top(parts.top, "full")
        st = top.structure
        part = UnifiedPartition(LoadSplit(0.2, 0.5, 0.5), parts.mass, top,
                                make_integrator("central-difference", st.M, st.C, st.K, dt), a_g,
                                base=parts.base,
                                base_integrator=make_integrator("cr", parts.base.M, parts.base.C,
                                                                parts.base.K, dt),
                                ground_disp=u_g, top_coupling=coupling)
        rec = Record(part.columns(), n_steps)
        part.bind(rec)
        propose, commit, record = kernels
        targets, out = np.zeros(2), []
        for n in range(n_steps):
            propose(part.kernel, n, targets)
            out.append([*targets, part.table_disp])
            commit(part.kernel, n, meas[n])
            record(part.kernel, part._record_columns, n, rec.data[n])
        runs.append((np.array(out), rec.data.copy(), part.top_integrator.x.copy()))
    for a, b in zip(*runs):
        assert _close(a, b)


def test_inner_loop_and_feedforward_kernels_compiled_equal_their_python_source():
    ub = get_preset("ub-3story")
    _, spec = actuator_specs(ub.kind.cfg, ParamSet(ub.params))
    rng = np.random.default_rng(8)
    x = rng.normal(size=(80, 5)) * [100.0, 1e-3, 1e-3, 1.0, 50.0]
    runs = []
    for step, feed_step, force_step in (
            (series_spring_step, table_feedforward_step, effective_force_step),
            (series_spring_step.py_func, table_feedforward_step.py_func,
             effective_force_step.py_func)):
        ctl = SeriesSpringForceControl(spec, 1e-3, 2e4, 15.0, extrapolate=True, dp_gain=1e-5)
        feed = TableFeedforward(1e-3, 0.002)
        force_loop = EffectiveForceControl(spec, 1e-3, 30.0, 0.8)
        runs.append([(step(ctl.kernel, *row), ctl.x_command, feed_step(feed.kernel, row[1]),
                      force_step(force_loop.kernel, *row[:4])) for row in x])
    assert _close(np.array(runs[0]), np.array(runs[1]))


def test_a_fault_switches_to_plain_steps_on_the_same_state(monkeypatch):
    # compiled up to the fault, plain from there (the loop's rule): the Python methods carry
    # on from the state the compiled block left, so the run equals an all-plain one
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=0.6,
                               faults=["sensor-dropout:storey2.drift@0.3"])
    assert compiled.report["timing"]["compiled_steps"] == 300
    assert compiled.status == plain.status and compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@pytest.mark.parametrize("mode", ["lead", "align"])
def test_cross_compensation_compiled_equals_plain(monkeypatch, mode):
    # the cross-compensation's rings and the table's lead of the ground run in the block
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=1.0, compensator="cross",
                               overrides={"cross.mode": mode})
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1000
    assert_same_run(compiled, plain)
