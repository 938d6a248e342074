"""The compiled steps of a preset against its plain-Python loop (shared by the lab tests).

One rehearsal as it runs by default (compiled blocks, :mod:`vlab.hybrid.loop`)
and one with ``COMPILED_STEPS`` off (every step through the loading system's
Python methods, whose parts call the same kernels one by one): every report
number and every history sample equal to 1e-9 relative (rounding only: the
matrix products of the integrators are summed in another order).
"""

from __future__ import annotations

import numpy as np

import vlab.hybrid.loop as loop
from vlab.hybrid.loop import HybridTest
from vlab.rehearsal import rehearse
from vlab.sweep import TIMING_COLUMNS, flatten_report

RTOL = 1e-9


def run_both(monkeypatch, lab: str, **kwargs):
    """(compiled, plain) results of ``rehearse(lab, **kwargs)``; the compiled one must be compiled."""
    compiled = rehearse(lab, **kwargs)
    assert compiled.report["timing"]["compiled_steps"] > 0, f"{lab} did not run compiled steps"
    with monkeypatch.context() as m:
        m.setattr(loop, "COMPILED_STEPS", False)
        plain = rehearse(lab, **kwargs)
    assert plain.report["timing"]["compiled_steps"] == 0
    return compiled, plain


def assert_same_run(compiled, plain) -> None:
    """Every report number and history sample of two runs equal within :data:`RTOL`."""
    a = {k: v for k, v in flatten_report(compiled.report).items()
         if k not in TIMING_COLUMNS and not k.startswith("timing.")}
    b = {k: v for k, v in flatten_report(plain.report).items()
         if k not in TIMING_COLUMNS and not k.startswith("timing.")}
    assert a.keys() == b.keys()
    for key, ref in b.items():
        v = a[key]
        if isinstance(ref, (int, float)) and not isinstance(ref, bool) and ref is not None:
            assert abs(v - ref) <= RTOL * max(abs(ref), 1e-12), (key, v, ref)
        else:
            assert v == ref, (key, v, ref)
    assert compiled.record.columns == plain.record.columns
    assert compiled.record.n == plain.record.n
    for name in plain.record.columns:
        x, ref = compiled.record[name], plain.record[name]
        scale = max(float(np.max(np.abs(ref), initial=0.0)), 1e-300)
        assert np.allclose(x, ref, rtol=RTOL, atol=RTOL * scale, equal_nan=True), name
    assert np.allclose(compiled.qpos, plain.qpos, rtol=RTOL, atol=1e-15)


def switch_to_plain_at(monkeypatch, step: int) -> None:
    """Rehearsals run compiled blocks up to ``step``, then plain steps (as from a fault's step on)."""
    import vlab.rehearsal

    class SwitchesToPlain(HybridTest):
        def run_steps(self, start, stop, progress=None):
            self.prepare()
            if not self._compiled:
                return self._run_plain(start, stop, progress)
            n, reason, go_on = self._run_compiled(start, min(step, stop), progress)
            return (n, reason) if not go_on else self._run_plain(n, stop, progress)
    monkeypatch.setattr(vlab.rehearsal, "HybridTest", SwitchesToPlain)
