"""Validating a user MIMO controller for lehigh-3story headless (fixtures ``vlab_lab``, ``vlab_plant``)."""

import numpy as np
import pytest

from lehigh_mimo_controller import ModelInverseMimo
from vlab.testing import assert_tracking, check_controller


@pytest.mark.slow
@pytest.mark.parametrize("vlab_lab", ["lehigh-3story"], indirect=True)
def test_the_model_inverse_completes_where_none_goes_unstable(vlab_lab):
    none = vlab_lab.rehearse(compensator="none", duration=4, seed=1)
    assert none.status == "aborted"
    mimo = vlab_lab.rehearse(compensator=ModelInverseMimo(), duration=4, seed=1)
    for ch in vlab_lab.channels:
        assert_tracking(mimo, ch, max_delay_ms=3, max_rms_error_pct=10)


def test_the_design_inverts_the_plant_at_low_frequency(vlab_plant):
    c = ModelInverseMimo()
    c.reset(vlab_plant)
    g0 = -vlab_plant.ss.C @ np.linalg.inv(vlab_plant.ss.A) @ vlab_plant.ss.B
    # at rest on a constant target the command is G(0)⁻¹ r: the LVDTs then read r
    r = np.array([0.01, -0.02, 0.005])
    for _ in range(10):
        u = c.step(0.0, r, r)
    np.testing.assert_allclose(g0 @ u, r, rtol=1e-9)


def test_the_controller_conforms():
    report = check_controller(ModelInverseMimo(), "lehigh-3story", duration=1.0)
    # its cost per step against the loop's budget is measured by benchmarks/, not asserted in a
    # test (wall clock); here: a float per call, NaN not passed on silently, deterministic
    assert report.deterministic
