"""OpenSees (openseespy genericClient) drives served labs: the hybrid response against truth.

The OpenSees client runs in a subprocess (with a timeout), the site in a thread of the test.
Short motions here (2 s); the full figures are measured with examples/opensees_vrths.py.
"""

import json
import subprocess
import sys
import threading

import numpy as np
import pytest

from vlab import metrics
from vlab.hybrid.reference import simulate_linear
from vlab.labs import get_preset
from vlab.labs import vrths_benchmark as vb
from vlab.labs.lehigh import LEHIGH_3STORY
from vlab.motion import load_motion
from vlab.params import ParamSet
from vlab.rehearsal import loop_motion, rehearse
from vlab.serve.interface import describe_keys
from vlab.serve.server import SiteServer
from vlab.serve.site import ExperimentalSite

pytestmark = pytest.mark.slow


def _drive(tmp_path, lab, overrides, ideal, ground, dt, integrator="NewmarkExplicit",
           algorithm="Linear", motion=None, pga_g=None, iterations=3):
    """Serve ``lab`` in a thread, run the OpenSees model in a subprocess; (disp, report)."""
    import openseespy.opensees  # noqa: F401  (the test extra; fails loudly when missing)
    preset = get_preset(lab)
    desc = describe_keys(preset, ParamSet(preset.params, overrides))
    maxd = None if motion is not None else 10.0
    (tmp_path / "describe.json").write_text(json.dumps(desc))
    np.save(tmp_path / "ground.npy", ground)
    out = tmp_path / "out"
    server = SiteServer(lambda: ExperimentalSite(lab, overrides, None, ideal, None, maxd,
                                                 "identified", motion, pga_g),
                        "127.0.0.1", 0, out, None, 60.0, False, log=lambda line: None)
    port = server.bind()
    codes = []
    th = threading.Thread(target=lambda: codes.append(server.serve()), daemon=True)
    th.start()
    try:
        p = subprocess.run([sys.executable, "-m", "vlab.serve.opensees_client",
                            str(tmp_path / "describe.json"), str(tmp_path / "ground.npy"), repr(dt),
                            str(port), str(tmp_path / "disp.npy"), "--integrator", integrator,
                            "--algorithm", algorithm, "--iterations", str(iterations)],
                           capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, p.stderr[-2000:]
        th.join(120)
    finally:
        server.shutdown()
    assert codes == [0]
    return np.load(tmp_path / "disp.npy"), json.loads((out / "report.json").read_text())


def _benchmark_motion(dt, duration=2.0):
    preset = get_preset("vrths-benchmark")
    mot = load_motion(preset.default_motion).scaled_to_pga(preset.default_pga_g)
    return np.asarray(mot.truncated(duration).resampled(dt).acc, float)


@pytest.mark.parametrize("integrator", ["NewmarkExplicit", "AlphaOS"])
def test_opensees_on_the_ideal_benchmark_matches_the_whole_structure(tmp_path, integrator):
    dt = 1.0 / 1024
    ag = _benchmark_motion(dt)
    disp, rep = _drive(tmp_path, "vrths-benchmark", None, True, ag, dt, integrator)
    x, _, _ = simulate_linear(vb.whole_structure(ParamSet(get_preset("vrths-benchmark").params,
                                                          None)), ag, dt)
    for i in range(3):       # exact response of the whole benchmark structure (Case 1)
        assert metrics.rms_error_pct(disp[:, i], x[1:, i]) < 1.0, i
    assert rep["intervals"]["count"] == len(ag) - 1
    assert rep["intervals"]["loop_steps"] == 4 * (len(ag) - 1)     # lab at 4096 Hz
    assert rep["client"]["integrator"] == "explicit" and rep["client"]["tangent_answers"] == 0
    msgs = rep["exchange"]["messages"]
    assert msgs["getForce"] >= len(ag) - 1, msgs


#: implicit analyses as users write them (Newton: ``test FixedNumIter 3``, or with 0
#: ``test NormDispIncr 1e-12 25``); CentralDifference, explicit, also corrects its trial
#: (it sends U_n, then U_{n+1} at the same time stamp) and is served by the same rule
IMPLICIT = [("Newmark", "Linear", 3), ("Newmark", "Newton", 3), ("Newmark", "KrylovNewton", 3),
            ("Newmark", "Newton", 0), ("HHT", "Linear", 3), ("GeneralizedAlpha", "Linear", 3),
            ("CentralDifference", "Linear", 3)]


@pytest.mark.parametrize("integrator,algorithm,iterations", IMPLICIT)
def test_opensees_implicit_on_the_ideal_benchmark_matches_the_whole_structure(tmp_path, integrator,
                                                                              algorithm,
                                                                              iterations):
    dt = 1.0 / 1024
    ag = _benchmark_motion(dt)
    disp, rep = _drive(tmp_path, "vrths-benchmark", None, True, ag, dt, integrator, algorithm,
                       iterations=iterations)
    x, _, _ = simulate_linear(vb.whole_structure(ParamSet(get_preset("vrths-benchmark").params,
                                                          None)), ag, dt)
    for i in range(3):       # exact response of the whole benchmark structure (Case 1)
        assert metrics.rms_error_pct(disp[:, i], x[1:, i]) < 1.5, i
    steps = len(ag) - 1
    # the rule: one interval per committed step, every force request before it from the tangent
    assert rep["client"]["integrator"] == "implicit" and rep["client"]["steps"] == steps
    # one interval per step (CentralDifference: its first step's trials are at t = 0)
    assert rep["intervals"]["count"] == steps - (integrator == "CentralDifference")
    # lab at 4096 Hz; HHT and GeneralizedAlpha stamp their trials t_k + α_f Δt (0.9, 0.8),
    # CentralDifference t_k
    assert 0 <= 4 * steps - rep["intervals"]["loop_steps"] <= 4
    assert rep["client"]["tangent_answers"] == rep["exchange"]["messages"]["getForce"] - 1


@pytest.mark.parametrize("integrator", ["Newmark", "HHT"])
def test_opensees_implicit_on_the_realistic_benchmark(tmp_path, integrator):
    dt = 1.0 / 1024
    ag = _benchmark_motion(dt)
    disp, rep = _drive(tmp_path, "vrths-benchmark", None, False, ag, dt, integrator)
    x, _, _ = simulate_linear(vb.whole_structure(ParamSet(get_preset("vrths-benchmark").params,
                                                          None)), ag, dt)
    assert rep["compensator"] == "ats" and rep["status"] == "completed"
    assert rep["client"]["integrator"] == "implicit"
    assert metrics.rms_error_pct(disp[:, 0], x[1:, 0]) < 10.0


def test_opensees_on_the_realistic_benchmark_with_the_default_compensator(tmp_path):
    dt = 1.0 / 1024
    ag = _benchmark_motion(dt)
    disp, rep = _drive(tmp_path, "vrths-benchmark", None, False, ag, dt)
    x, _, _ = simulate_linear(vb.whole_structure(ParamSet(get_preset("vrths-benchmark").params,
                                                          None)), ag, dt)
    assert rep["compensator"] == "ats" and rep["status"] == "completed"
    assert metrics.rms_error_pct(disp[:, 0], x[1:, 0]) < 10.0
    assert rep["limits"]["actuator"]["stroke"][0] > 0


def test_opensees_on_the_ideal_lehigh_3story_matches_rehearse(tmp_path):
    sets = {"damper.control": "passive-on"}
    res = rehearse("lehigh-3story", duration=2.0, overrides=sets, ideal=True)
    preset = get_preset("lehigh-3story")
    p = ParamSet(preset.params, sets)
    dt, _ = LEHIGH_3STORY.loop_steps(p)
    # the motion the rehearsal applied: the lab's default factors are folded into it
    _, on_loop = loop_motion(preset, None, None, None, 2.0, None, dt, sets)
    ag = np.asarray(on_loop.acc, float)
    disp, rep = _drive(tmp_path, "lehigh-3story", sets, True, ag, dt)
    n = min(len(disp), res.record.n)
    for i in range(3):
        h = res.record[f"hybrid.floor{i + 1}.disp"][:n]
        assert metrics.rms_error_pct(disp[:n, i], h) < 3.0, i
    assert rep["damper_control"] == "passive-on"


#: the motion the Lehigh tests apply on both sides (the lab's default record, at its default PGA)
LEHIGH_MOTION = "synthetic:clough-penzien?duration=30&omega_g=15.6&zeta_g=0.6&seed=1940"
LEHIGH_PGA_G = 0.15


def _lehigh_against_rehearse(tmp_path, lab, sets, integrator, duration=2.0):
    """Serve a Lehigh lab with --motion to OpenSees; rms error (%) per floor against rehearse."""
    res = rehearse(lab, duration=duration, overrides=sets, ideal=True, motion=LEHIGH_MOTION,
                   pga_g=LEHIGH_PGA_G)
    preset = get_preset(lab)
    dt, _ = preset.kind.loop_steps(ParamSet(preset.params, sets))
    _, on_loop = loop_motion(preset, LEHIGH_MOTION, LEHIGH_PGA_G, None, duration, None, dt, sets)
    ag = np.asarray(on_loop.acc, float)
    disp, rep = _drive(tmp_path, lab, sets, True, ag, dt, integrator, motion=LEHIGH_MOTION,
                       pga_g=LEHIGH_PGA_G)
    n = min(len(disp), res.record.n)
    errs = [metrics.rms_error_pct(disp[:n, i], res.record[f"hybrid.floor{i + 1}.disp"][:n])
            for i in range(disp.shape[1])]
    return errs, rep


@pytest.mark.parametrize("integrator", ["NewmarkExplicit", "Newmark"])
def test_lehigh_3story_clipped_optimal_served_with_the_motion_matches_rehearse(tmp_path, integrator):
    sets = {"damper.control": "clipped-optimal"}
    errs, rep = _lehigh_against_rehearse(tmp_path, "lehigh-3story", sets, integrator)
    assert max(errs) < 3.0, errs
    assert rep["damper_control"] == "clipped-optimal" and rep["status"] == "completed"
    assert rep["motion"]["name"] == LEHIGH_MOTION and rep["motion"]["pga_g"] == pytest.approx(0.15)
    assert rep["client"]["integrator"] == ("implicit" if integrator == "Newmark" else "explicit")


@pytest.mark.parametrize("integrator", ["NewmarkExplicit", "Newmark"])
def test_lehigh_9story_served_matches_rehearse(tmp_path, integrator):
    sets = {"damper.control": "passive-on"}
    errs, rep = _lehigh_against_rehearse(tmp_path, "lehigh-9story", sets, integrator)
    assert len(errs) == 9 and max(errs) < 3.0, errs
    assert rep["interface"]["dofs"] == ["floor1", "floor2", "floor3"]
