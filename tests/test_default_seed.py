"""A rehearsal given no seed uses a fixed default: the same command gives the same report."""

import numpy as np

from vlab.rehearsal import DEFAULT_SEED, rehearse
from vlab.report import format_report


def test_default_seed_is_fixed_stated_and_changed_by_seed():
    a = rehearse("vrths-benchmark", duration=0.05)
    b = rehearse("vrths-benchmark", duration=0.05)
    c = rehearse("vrths-benchmark", duration=0.05, seed=DEFAULT_SEED + 1)
    assert a.report["seed"] == b.report["seed"] == DEFAULT_SEED == 0
    assert c.report["seed"] == 1
    col = next(k for k in a.record.columns if k.endswith(".measured"))
    np.testing.assert_array_equal(a.record[col], b.record[col])   # sensor noise drawn alike
    assert not np.array_equal(a.record[col], c.record[col])       # another seed, another draw
    assert a.accuracy == b.accuracy
    assert "seed        0" in format_report(a.report)
