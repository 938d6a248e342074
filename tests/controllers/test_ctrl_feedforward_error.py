"""Feed-forward error compensation (Elkhoraibi & Mosalam 2007; seed 003)."""

import numpy as np
import pytest

from ctrl_harness import DiscretePlant, run_loop, smooth_target
from vlab.controllers.base import PlantModel
from vlab.controllers.feedforward_error import (FeedforwardError, fit_error_table,
                                                identification_commands)
from vlab.errors import InputError

DT = 1 / 1024


def pure_delay(k):
    return DiscretePlant([[0.0]], [1.0], [1.0], delay_samples=k)


@pytest.mark.parametrize("degree", [None, 1, 3])
def test_pure_delay_error_is_delay_times_velocity(degree):
    """For y(t) = x(t − τ), x − y ≈ τ·ẋ: the identified function's slope is τ (6 %).

    The regression on velocity also absorbs the τ³ ẋ⃛/6 term of the delay,
    whose correlation with ẋ is negative: about −3 % here.
    """
    k = 20
    plant = pure_delay(k)
    comp = FeedforwardError(v_max=0.05, degree=degree)
    comp.reset(PlantModel(dt=DT, simulate=plant.simulate))
    for v in (0.005, 0.02, 0.04):
        assert comp.error_estimate(v) == pytest.approx(k * DT * v, rel=0.06)
        assert comp.error_estimate(-v) == -comp.error_estimate(v)


def test_velocity_dependent_error_is_captured():
    """A plant whose lag grows with speed (an error ∝ v|v|): the table bends, a line would not."""
    class Saturating:
        def simulate(self, cmd):
            v = np.gradient(cmd, DT)
            return cmd - 0.4 * v * np.abs(v)

    comp = FeedforwardError(v_max=0.1)
    comp.reset(PlantModel(dt=DT, simulate=Saturating().simulate))
    assert comp.table_v[-1] > 0.06          # the table covers the velocities checked
    for v in (0.02, 0.04, 0.06):
        assert comp.error_estimate(v) == pytest.approx(0.4 * v * v, rel=0.1)
    # beyond the table: the secant through the origin and the last point (an underestimate here)
    assert comp.error_estimate(0.2) == pytest.approx(0.2 * comp.table_e[-1] / comp.table_v[-1])


def test_table_is_odd_and_monotone():
    rng = np.random.default_rng(0)
    v = rng.uniform(-1, 1, 20000)
    e = 0.02 * v + 0.003 * rng.standard_normal(v.size)
    tv, te = fit_error_table(v, e, n_bins=30)
    assert tv[0] == 0 and te[0] == 0
    assert np.all(np.diff(tv) > 0) and np.all(np.diff(te) >= 0)
    np.testing.assert_allclose(te, 0.02 * tv, atol=5e-4)


def test_identification_commands_reach_their_velocity():
    cmds = identification_commands(DT, 0.2, levels=(0.5, 1.0))
    for c, level in zip(cmds, (0.5, 1.0)):
        assert np.max(np.abs(np.gradient(c, DT))) == pytest.approx(0.2 * level, rel=1e-9)


def test_without_simulate_uses_the_delay():
    comp = FeedforwardError()
    comp.reset(PlantModel(dt=DT, delay_s=0.015))
    assert comp.error_estimate(0.3) == pytest.approx(0.015 * 0.3)


def test_step_adds_the_error_at_the_target_velocity():
    comp = FeedforwardError()
    comp.reset(PlantModel(dt=DT, delay_s=0.01))
    t = np.arange(5) * DT
    out = [comp.step(tk, 0.2 * tk, 0.0) for tk in t]
    assert out[-1] == pytest.approx(0.2 * t[-1] + 0.01 * 0.2)


def test_compensates_a_pure_delay_in_the_loop():
    k = 20
    plant = pure_delay(k)
    target = smooth_target(DT, 8.0)
    model = PlantModel(dt=DT, delay_s=k * DT, simulate=plant.simulate)
    before = run_loop(FeedforwardError.__mro__[1](), plant, model, target)
    after = run_loop(FeedforwardError(), plant, model, target)
    assert before.delay_ms == pytest.approx(k * DT * 1e3, abs=0.1)
    assert abs(after.delay_ms) < 0.15 * before.delay_ms


@pytest.mark.parametrize("kw", [dict(v_max=0.0), dict(levels=()), dict(band_hz=(5.0, 1.0)),
                                dict(duration_s=1.0), dict(n_bins=1), dict(degree=2)])
def test_bad_parameters(kw):
    with pytest.raises(InputError):
        FeedforwardError(**kw)


def test_bad_simulate_output_is_reported():
    comp = FeedforwardError()
    with pytest.raises(InputError, match="shape"):
        comp.reset(PlantModel(dt=DT, simulate=lambda c: c[:-1]))
