"""OpenSees drives the vRTHS benchmark's virtual specimen through ``vlab serve``.

The numerical part of the benchmark (floors 1–3 less the specimen at floor 1)
is built in OpenSees from ``vlab describe vrths-benchmark --json`` alone
(:mod:`vlab.serve.opensees_client`: lumped masses, the K and C matrices as
zero-length springs and dashpots, the specimen's ground-inertia share
``−m_e ü_g`` as a nodal load, one ``genericClient`` element on floor 1), and
integrated with ``NewmarkExplicit`` (or ``AlphaOS``, or an implicit one:
``Newmark``, ``HHT``, ``GeneralizedAlpha`` with ``Linear``, ``Newton`` or
``KrylovNewton`` and ``test FixedNumIter 3``) at Δt = 1/1024 s while
``vlab serve`` runs the lab's loading system at 4096 Hz. The result is
compared with the exact response of the whole benchmark structure (Case 1).

Run it:   python examples/opensees_vrths.py                 (ideal loading system, 2 s)
          python examples/opensees_vrths.py --realistic --duration 20
          python examples/opensees_vrths.py --integrator HHT --algorithm Newton
Needs:    pip install 'vlab[opensees]'  (Debian: libgfortran5 liblapack3 libblas3)
"""

import argparse
import json
import re
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from vlab import metrics
from vlab.hybrid.reference import simulate_linear
from vlab.labs import get_preset
from vlab.labs import vrths_benchmark as vb
from vlab.motion import load_motion
from vlab.params import ParamSet
from vlab.serve.opensees_client import ALGORITHMS, INTEGRATORS, run_analysis

LAB = "vrths-benchmark"


def start_server(args: list, out: Path):
    """``vlab serve`` on a free loopback port; return (process, port, log lines)."""
    proc = subprocess.Popen([sys.executable, "-m", "vlab", "serve", LAB, "--port", "0", "--out",
                             str(out), *args], stderr=subprocess.PIPE, text=True)
    lines, ready, port = [], threading.Event(), []

    def pump():
        for line in proc.stderr:
            lines.append(line)
            m = re.search(r"listening on [\d.]+:(\d+)", line)
            if m and not port:
                port.append(int(m.group(1)))
                ready.set()
    threading.Thread(target=pump, daemon=True).start()
    if not ready.wait(600):
        proc.kill()
        raise SystemExit("vlab serve did not start:\n" + "".join(lines))
    return proc, port[0], lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0, help="seconds of the default motion")
    ap.add_argument("--realistic", action="store_true", help="servo-hydraulic actuator + default "
                    "compensator instead of the ideal loading system")
    ap.add_argument("--integrator", default="NewmarkExplicit", choices=list(INTEGRATORS))
    ap.add_argument("--algorithm", default="Linear", choices=list(ALGORITHMS),
                    help="solution algorithm (Newton ones: test FixedNumIter 3)")
    ap.add_argument("--dt", type=float, default=1.0 / 1024, help="OpenSees time step, s")
    a = ap.parse_args()

    desc = json.loads(subprocess.run([sys.executable, "-m", "vlab", "describe", LAB, "--json"],
                                     capture_output=True, text=True, check=True).stdout)
    preset = get_preset(LAB)
    motion = load_motion(preset.default_motion).scaled_to_pga(preset.default_pga_g)
    ground = np.asarray(motion.truncated(a.duration).resampled(a.dt).acc, float)

    with tempfile.TemporaryDirectory() as tmp:
        proc, port, log = start_server([] if a.realistic else ["--ideal"], Path(tmp))
        try:
            res = run_analysis(desc, ground, a.dt, port, integrator=a.integrator,
                               algorithm=a.algorithm)
            code = proc.wait(120)
        finally:
            if proc.poll() is None:
                proc.kill()
        report = json.loads((Path(tmp) / "report.json").read_text())
    if code != 0:
        raise SystemExit(f"vlab serve exited {code}:\n" + "".join(log))

    # the exact response of the whole benchmark structure (Case 1) on the same motion
    x, _, _ = simulate_linear(vb.whole_structure(ParamSet(preset.params, None)), ground, a.dt)
    simulated = res["steps"] * a.dt
    ex = report["exchange"]
    print(f"OpenSees {a.integrator} + {a.algorithm} at dt = {a.dt:.6g} s against vlab serve {LAB} "
          f"({'realistic, ' + str(report['compensator']) if a.realistic else 'ideal'}, lab loop "
          f"{1 / report['timing']['dt_control_s']:.0f} Hz)")
    print(f"  {res['steps']} steps, {simulated:.2f} s of test in {res['wall_s']:.2f} s wall: "
          f"{1e3 * res['wall_s'] / res['steps']:.3f} ms per step, real-time factor "
          f"{simulated / res['wall_s']:.2f}")
    print(f"  server: {report['intervals']['count']} intervals, latency per get-request "
          f"{ex['latency_ms']['mean']:.3f} ms mean ({ex['latency_ms']['p50']:.3f} median); CPU per "
          f"step: OpenSees {1e3 * res['cpu_s'] / res['steps']:.3f} ms, server "
          f"{1e3 * ex['connection_cpu_s'] / res['steps']:.3f} ms")
    msgs = ex["messages"]
    per_step = sum(v for k, v in msgs.items() if k != "DIE") / res["steps"]
    print(f"  client seen as {report['client']['integrator']}: {per_step:.2f} messages per step "
          f"({', '.join(f'{k} {v}' for k, v in msgs.items() if v)}), "
          f"{report['client']['tangent_answers']} force requests answered from the tangent "
          f"{report['interface']['stiffness_answered'][0][0]:.6g} N/m")
    for i in range(3):
        err = metrics.rms_error_pct(res["disp"][:, i], x[1:, i])
        print(f"  floor{i + 1}: RMS error vs the exact whole structure {err:.3f} %")
    if "actuator" in report["tracking"]:
        print(f"  actuator tracking RMS error {report['tracking']['actuator']['rms_error_pct']:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
