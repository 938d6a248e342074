"""The rehearsal loop against the bare MuJoCo loop of its own model, every preset.

Run on demand (not a test):  python benchmarks/bare_loop.py [--duration S] [--repeat N] [LAB ...]

For each preset this runs one default rehearsal (seed 1) and then, in the same
process, a *bare loop* on the very model that rehearsal compiled: per control
step it writes ``ctrl``, calls ``mj_step`` with the same number of physics
substeps and reads one sensor — nothing else. The ratio of the two loop wall
times is what vlab's Python around MuJoCo costs (the loading system, sensors,
partition, integrator, compensator, interlocks, histories). Both times are the
median over ``--repeat`` runs; the ratio is the figure of issue 15. "compiled" is
how many of the rehearsal's steps ran as compiled blocks (``vlab.hybrid.loop``).
"""

import argparse
import statistics
import time

import mujoco
import numpy as np

from vlab.labs import PRESET_IDS
from vlab.rehearsal import rehearse


def bare_loop_s(model: mujoco.MjModel, nsub: int, steps: int) -> float:
    """Wall time of ``steps`` control steps of ctrl write + mj_step(nsub) + one sensor read, s."""
    data = mujoco.MjData(model)
    ctrl, sensordata = data.ctrl, data.sensordata
    value = np.zeros(model.nu)
    sink = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        ctrl[:] = value
        mujoco.mj_step(model, data, nsub)
        sink += sensordata[0] if model.nsensordata else 0.0
    return time.perf_counter() - t0


def measure(lab: str, duration: float, repeat: int) -> tuple[float, float, int, int]:
    loop, bare = [], []
    for _ in range(repeat):
        r = rehearse(lab, seed=1, duration=duration)
        nsub = round(r.report["timing"]["dt_control_s"] / r.report["timing"]["dt_physics_s"])
        loop.append(r.report["timing"]["wall_s"])
        bare.append(bare_loop_s(r.model, nsub, r.record.n))
    return (statistics.median(loop), statistics.median(bare), r.record.n,
            r.report["timing"]["compiled_steps"])


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("labs", nargs="*", default=list(PRESET_IDS), help="preset ids (default: all)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3, help="runs per lab (median shown)")
    a = ap.parse_args()
    print(f"{'lab':<20} {'steps':>7} {'compiled':>9} {'rehearsal loop s':>17} {'bare loop s':>12} "
          f"{'ratio':>7}")
    for lab in a.labs:
        loop, bare, steps, compiled = measure(lab, a.duration, a.repeat)
        print(f"{lab:<20} {steps:>7} {compiled:>9} {loop:>17.3f} {bare:>12.3f} {loop / bare:>7.2f}",
              flush=True)


if __name__ == "__main__":
    main()
