"""The shake-table kind's compiled steps (``vlab/labs/shake_table/compiled.py``) against its plain loop.

Each of the kind's partitions with the realistic table — the conventional test
(examples/frame_on_table), the table under a computed support (that lab file
with a ``[substructure]``) and the force-based partition
(examples/frame_on_table_force) — compiled and one step at a time through the
Python methods: every report number, history sample and joint position equal
to 1e-9 relative (tests/compiled_harness.py), with the table under its tuned
TVC (the default) and under the PID servo (``table.control = pid``); also with
a user's Python compensator on the force channel and for a run stopped by an
interlock. The ideal loading system (``--ideal``,
:class:`~vlab.labs.shake_table.loading.IdealLoading`) and the pure-delay one
(``table.model = pure-delay``, with the force channel also ``force.model =
pure-delay``: :class:`~vlab.labs.shake_table.pure_delay.PureDelayLoading`;
their block ``vlab/labs/shake_table/ideal_compiled.py``) with each partition
likewise, every step compiled.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both, switch_to_plain_at
from vlab.controllers.kernel import KernelController, kernel
from vlab.jit import ENABLED

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TABLE = EXAMPLES / "frame_on_table" / "frame_on_table.toml"
FORCE = str(EXAMPLES / "frame_on_table_force" / "frame_on_table_force.toml")


@pytest.fixture(scope="module")
def support(tmp_path_factory) -> str:
    """The table-only lab file on a computed SDOF support (4000 kg, 4e6 N/m, 4000 N·s/m)."""
    d = tmp_path_factory.mktemp("support") / "lab"
    shutil.copytree(TABLE.parent, d)
    f = d / TABLE.name
    f.write_text(f.read_text().replace(
        '[partition]\ntype = "table"',
        '[substructure]\nmasses = [4000.0]\nstiffnesses = [4.0e6]\ndampings = [4000.0]\n\n'
        '[partition]\ntype = "table"') + '\n')
    return str(f)


class Gain:
    """A user's force compensator in plain Python."""

    def step(self, t, target, measured):
        return 1.02 * target


@kernel
def gain_kernel(state, t, target, measured):
    return state[0] * target


class KernelGain(KernelController):
    """:class:`Gain` as a kernel controller (compiled, no Python in the step)."""

    kernel = gain_kernel

    def reset(self, plant):
        self.state = np.array([1.02])


def _lab(name, support):
    return {"table": str(TABLE), "support": support, "force": FORCE}[name]


@pytest.mark.parametrize("control", ["tvc", "pid"])
@pytest.mark.parametrize("name", ["table", "support", "force"])
def test_compiled_equals_plain(monkeypatch, support, name, control):
    compiled, plain = run_both(monkeypatch, _lab(name, support), seed=1, duration=0.5,
                               overrides={"table.control": control})
    assert compiled.report["table_control"]["control"] == control
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert np.max(np.abs(plain.record["table.measured"])) > 0          # the table moved
    assert_same_run(compiled, plain)


def test_a_users_force_compensator_runs_in_the_compiled_block(monkeypatch):
    compiled, plain = run_both(monkeypatch, FORCE, seed=2, duration=0.4, compensator=Gain())
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert_same_run(compiled, plain)
    kernel_run, _ = run_both(monkeypatch, FORCE, seed=2, duration=0.4, compensator=KernelGain())
    assert_same_run(kernel_run, plain)


def test_an_interlock_stops_both_at_the_same_step(monkeypatch):
    compiled, plain = run_both(monkeypatch, str(TABLE), seed=1, duration=2.0,
                               overrides={"table.stroke": 1e-3})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@pytest.mark.parametrize("name", ["table", "support", "force"])
def test_ideal_compiled_equals_plain(monkeypatch, support, name):
    compiled, plain = run_both(monkeypatch, _lab(name, support), seed=1, duration=0.5, ideal=True)
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert np.max(np.abs(plain.record["table.measured"])) > 0
    assert_same_run(compiled, plain)


# whole and fractional steps of delay; the force channel delayed apart from the table
PURE_DELAY = [("table", {"table.delay_ms": 7.3}), ("support", {"table.delay_ms": 3.0}),
              ("force", {"table.delay_ms": 2.2, "force.model": "pure-delay",
                         "force.delay_ms": 4.6}),
              ("force", {"table.delay_ms": 0.0})]


@pytest.mark.parametrize("name, overrides", PURE_DELAY,
                         ids=["table", "support", "force", "force-ideal-actuator"])
def test_pure_delay_compiled_equals_plain(monkeypatch, support, name, overrides):
    compiled, plain = run_both(monkeypatch, _lab(name, support), seed=1, duration=0.5,
                               overrides={"table.model": "pure-delay", **overrides})
    assert compiled.report["loading_model"]["kind"] == "pure-delay"
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == plain.record.n
    assert np.max(np.abs(plain.record["table.stroke"])) > 0
    assert_same_run(compiled, plain)


def test_plain_steps_take_over_the_state_a_pure_delay_block_left(monkeypatch):
    """Blocks to step 300, then the plain steps (the delays' history, the kinematics, the force)."""
    ov = {"table.model": "pure-delay", "table.delay_ms": 2.2, "force.model": "pure-delay",
          "force.delay_ms": 4.6}
    with monkeypatch.context() as m:
        switch_to_plain_at(m, 300)
        compiled, plain = run_both(m, FORCE, seed=1, duration=0.5, overrides=ov)
    assert compiled.report["timing"]["compiled_steps"] == 300 and compiled.record.n == 500
    assert_same_run(compiled, plain)
