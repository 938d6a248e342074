"""berkeley-insulator's compiled steps against its plain loop (tests/compiled_harness.py)."""

import mujoco
import numpy as np
import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.jit import ENABLED
from vlab.rehearsal import rehearse

pytestmark = pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")

LAB = "berkeley-insulator"


@pytest.mark.slow
def test_default_rehearsal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=1.5)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 1500
    assert_same_run(compiled, plain)


@pytest.mark.slow
def test_three_variable_control_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=2, duration=0.5,
                               overrides={"table.control": "tvc"})
    assert compiled.report["timing"]["compiled_steps"] == 500
    assert_same_run(compiled, plain)


@pytest.mark.slow
def test_an_interlock_stops_both_at_the_same_step_with_the_same_reason(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=1.0,
                               overrides={"table.stroke": 0.004})
    assert plain.status == "aborted" and "stroke limit" in plain.abort_reason
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


@pytest.mark.slow
def test_a_fault_switches_to_the_plain_steps_on_the_shared_state(monkeypatch):
    # compiled until the fault at 0.3 s, plain after it: the same run as plain throughout
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.6,
                               faults=["valve-stuck@0.3"])
    assert compiled.report["timing"]["compiled_steps"] == 300
    assert_same_run(compiled, plain)


def test_ideal_table_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.5, ideal=True)
    assert compiled.report["timing"]["compiled_steps"] == 500
    assert_same_run(compiled, plain)


@pytest.mark.slow
def test_a_sensor_fault_acts_on_the_plain_steps_after_the_compiled_ones(monkeypatch):
    # the DAQ is read through SensorArray.read after the fault (where the fault is installed):
    # the frozen load cell trips the stale-sensor watchdog 128 ms later
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.6,
                               faults=["sensor-dropout:specimen.load_cell@0.2"])
    assert plain.status == "aborted" and "load cell 'specimen.load_cell'" in plain.abort_reason
    assert "no new sample" in plain.abort_reason and plain.record.n == 328
    assert compiled.abort_reason == plain.abort_reason
    assert_same_run(compiled, plain)


class _Lead:
    """A user's controller: plain Python, one call per step."""

    def step(self, t, target, measured):
        return 1.01 * target


@pytest.mark.parametrize("compensator", [_Lead(), "none"], ids=["user", "none"])
def test_compensators_without_kernels_run_in_the_compiled_block(monkeypatch, compensator):
    """Called from the block through object mode: every step compiled, the plain loop's run."""
    compiled, plain = run_both(monkeypatch, LAB, seed=1, duration=0.3, compensator=compensator)
    assert compiled.status == plain.status == "completed"
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 300
    assert_same_run(compiled, plain)


def test_disableflags_view_is_the_models_option():
    from vlab.labs.berkeley_insulator.kernels import disableflags_view
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint type='slide'/><geom size='.1'/></body></worldbody>"
        "</mujoco>")
    view = disableflags_view(model)
    bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    view[0] |= bit
    assert model.opt.disableflags == bit
    model.opt.disableflags = 0
    assert int(view[0]) == 0 and view.dtype == np.intc


def test_bare_table_steps_equal_the_rigs_python_methods():
    from vlab.labs.berkeley_insulator import PARAMS, TableRig, bare_table_simulate
    from vlab.params import ParamSet
    p = ParamSet(PARAMS, {})
    cmd = 0.01 * np.sin(2 * np.pi * 3.0 * np.arange(400) * 1e-3)
    rig = TableRig(p, cmd.size, np.random.default_rng(0), specimen=False)
    want = np.empty(cmd.size)
    for k in range(cmd.size):
        rig.drive(cmd[k])
        rig.specimen.advance()
        rig.measure(k + 1)
        want[k] = rig.x_meas
    assert np.array_equal(bare_table_simulate(p, cmd), want)
    assert np.max(np.abs(want)) > 0.005          # the table moved


def test_controller_kernels_equal_their_interpreted_source():
    """Feed-forward error (table and polynomial) and TVC: compiled = ``py_func``, to the bit."""
    from vlab.controllers.base import PlantModel
    from vlab.controllers.feedforward_error import FeedforwardError, feedforward_error_step
    from vlab.labs.berkeley_insulator import PARAMS, actuator_specs, tvc_settings
    from vlab.loading.tvc import ThreeVariableController, tvc_step
    from vlab.params import ParamSet
    dt = 1e-3
    t = np.arange(300) * dt
    x = 0.02 * np.sin(2 * np.pi * 2.0 * t) + 0.005 * np.sin(2 * np.pi * 11.0 * t)
    for degree in (None, 3):
        outs = []
        for fn in (feedforward_error_step, feedforward_error_step.py_func):
            comp = FeedforwardError(v_max=0.5, degree=degree)
            comp.reset(PlantModel(dt=dt, delay_s=0.004))
            outs.append([fn(comp.kernel, v) for v in x])
        assert outs[0] == outs[1] and outs[0][10] != x[10]
    p = ParamSet(PARAMS, {"table.tvc_dp_gain": 1e-5})
    (spec,) = actuator_specs(p)
    settings = tvc_settings(p)
    outs = []
    for fn in (tvc_step, tvc_step.py_func):
        tvc = ThreeVariableController(settings, spec, dt)
        outs.append([fn(tvc.kernel, v, 0.9 * v, 3.0 * v, 1e4 * v) for v in x])
    assert outs[0] == outs[1] and max(map(abs, outs[0])) > 0.1


def _conventional_test_in_python(p, acc, noise, seed):
    """The conventional test's loop in Python, through Specimen's and SensorArray's methods."""
    from vlab.labs.berkeley_insulator import reference as ref
    from vlab.labs.berkeley_insulator.parameters import loop_steps
    from vlab.loading.sensors import SensorArray
    from vlab.specimen import Specimen
    n = acc.size - 1
    sp = Specimen(ref.build_conventional(p), loop_steps(p)[0], ref.rk4_physics_step(p),
                  integrator="rk4")
    arr = SensorArray(ref._cst_sensors(p), sp, n, np.random.default_rng(seed), ideal=not noise)
    out = np.zeros((n + 1, len(arr.sensors)))
    opt, no_sensors = sp.model.opt, int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    opt.gravity[0] = -acc[0]
    sp.sense()
    out[0] = arr.read(0)
    for k in range(n):
        opt.gravity[0] = -0.5 * (acc[k] + acc[k + 1])
        opt.disableflags |= no_sensors
        sp.advance()
        opt.disableflags &= ~no_sensors
        opt.gravity[0] = -acc[k + 1]
        sp.sense()
        out[k + 1] = arr.read(k + 1)
    return out


@pytest.mark.parametrize("noise", [False, True])
def test_conventional_test_compiled_equals_its_python_loop(noise):
    from vlab.labs.berkeley_insulator import PARAMS, conventional_test
    from vlab.params import ParamSet
    p = ParamSet(PARAMS, {"support.frequency_hz": 4.7})
    rng = np.random.default_rng(3)
    acc = np.cumsum(rng.standard_normal(2001)) * 0.05       # 2 s of a rough ground motion, m/s²
    got = conventional_test(p, acc, seed=5, noise=noise)
    want = _conventional_test_in_python(p, acc, noise, seed=5)
    np.testing.assert_array_equal(got["support.disp"], want[:, 0])
    np.testing.assert_array_equal(got["insulator.base_force"], -want[:, 2])
    np.testing.assert_array_equal(got["insulator.strain_b"], want[:, 5])
