"""lehigh-3story / lehigh-9story delay stability (vlab.labs.lehigh.planning) against the full
simulation: the pure-delay actuators (``actuator.model=pure-delay``), bisection on the delay at
which the rehearsal first goes unstable after a ground pulse.

Tolerance 10 % (the issue's): the prediction linearises the MR dampers (a describing function
at the test's stroke amplitude and currents) and the frame; the simulation integrates the
nonlinear dampers, the semi-active law and the discrete loop.
"""

import math
import warnings

import numpy as np
import pytest

import delay_bisection as db
from vlab.labs import get_preset
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

#: the pulse test's peak ground acceleration, g (damper strokes ≈ 0.02–1 mm: pre-yield)
PGA_G = 0.05
#: the probe run's delay (stable in every case), ms, and the part of its record left out, s
PROBE_MS = 1.0
PROBE_SKIP_S = 0.5


def _run(lab_id, motion, overrides, tau_ms):
    return rehearse(lab_id, motion=motion, pga_g=PGA_G, duration=5, seed=1,
                    overrides={**overrides, "actuator.model": "pure-delay",
                               "actuator.delay_ms": tau_ms})


def _grows(lab_id, motion, overrides, tau_ms, f_cr):
    """Whether a floor's motion near the crossing grows after the pulse (a stop counts)."""
    r = _run(lab_id, motion, overrides, tau_ms)
    if r.status != "completed":
        return True
    dt = r.report["timing"]["dt_control_s"]
    return any(db.grows_near(r.record[f"act{i}.measured"], dt, f_cr) for i in (1, 2, 3))


def _predictions(lab_id, motion, overrides):
    """Dampers removed, and linearised at the pulse test's operating point (a probe run)."""
    from vlab.labs.lehigh import planning as pl
    preset = get_preset(lab_id)
    lab, p = preset.kind, ParamSet(preset.params, overrides)
    probe = _run(lab_id, motion, overrides, PROBE_MS)
    assert probe.status == "completed", probe.abort_reason
    op = pl.damper_operating_point(lab, probe.record, probe.report["timing"]["dt_control_s"],
                                   PROBE_SKIP_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return pl.predicted_critical_delay(lab, p), pl.predicted_critical_delay(lab, p, op)


#: the default (overdriven clipped-optimal) and passive-off dampers on 3 storeys; passive-off and
#: passive-on on 9 (its default law is not covered: see the module's closing note)
CASES = [("lehigh-3story", {}), ("lehigh-3story", {"damper.control": "passive-off"}),
         ("lehigh-9story", {"damper.control": "passive-on"}),
         ("lehigh-9story", {"damper.control": "passive-off"})]


@pytest.mark.slow
@pytest.mark.parametrize("lab_id,overrides", CASES,
                         ids=["3story-odcoc", "3story-passive-off", "9story-passive-on",
                              "9story-passive-off"])
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path, lab_id, overrides):
    """The predicted critical delay (dampers linearised at the pulse test's stroke amplitude and
    currents, less the integrator's lag) against the delay at which the pure-delay rehearsal
    first goes unstable: six bisection steps in [0.5, 1.5] × the prediction (resolution
    1.6 %), within 10 %. The dampers-removed prediction is printed beside it (the table of the
    closing note): it misses the semi-active damper by more than 10 %."""
    motion = db.pulse(tmp_path / "pulse.csv")
    removed, lin = _predictions(lab_id, motion, overrides)
    tau = 1e3 * lin["critical_delay_s"]
    f_cr = lin["critical_frequency_hz"]
    found, lo, hi = db.bisect(lambda t: _grows(lab_id, motion, overrides, t, f_cr),
                              0.5 * tau, 1.5 * tau)
    tau0 = 1e3 * removed["critical_delay_s"]
    d = lin["dampers"]
    print(f"{lab_id} {overrides or 'default'}: found {found:.3f} ms [{lo:.3f}, {hi:.3f}]; "
          f"predicted, dampers linearised {tau:.3f} ms at {f_cr:.2f} Hz ({100 * (tau / found - 1):+.1f} %; "
          + ", ".join(f"X={1e3 * x['amplitude_m']:.3f} mm k={x['k_eq_n_m'] / 1e6:.1f} MN/m "
                      f"c={x['c_eq_n_s_m'] / 1e6:.3f} MN·s/m" for x in d)
          + f"), dampers removed {tau0:.3f} ms ({100 * (tau0 / found - 1):+.1f} %); integrator lag "
          f"{1e3 * lin['integrator_lag_s']:.3f} ms")
    assert found == pytest.approx(tau, rel=0.10)
