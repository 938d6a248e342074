"""The vRTHS benchmark controller of this folder, validated through vlab's pytest plugin."""

import pytest

from vlab.testing import assert_tracking, check_controller
from vrths_taylor_controller import TaylorCompensator

BENCHMARK = pytest.mark.parametrize("vlab_lab", ["vrths-benchmark"], indirect=True)


@BENCHMARK
def test_taylor_compensator_conforms(vlab_lab):
    report = check_controller(TaylorCompensator(), vlab_lab, duration=1.0)
    assert report.deterministic


@BENCHMARK
def test_taylor_compensator_meets_the_benchmark_targets(vlab_lab):
    result = vlab_lab.rehearse(compensator=TaylorCompensator(), duration=10, seed=1)
    assert_tracking(result, "actuator", max_delay_ms=2)
    assert result.report["benchmark"]["J2"] < 10


@BENCHMARK
def test_without_compensation_the_interlock_stops_the_test(vlab_lab):
    result = vlab_lab.rehearse(compensator="none", duration=10, seed=1)
    assert result.status == "aborted" and "instability" in result.abort_reason
