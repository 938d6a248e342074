"""Sweeps locally and on a loopback Dask cluster: cases per minute, and the cluster's overhead.

Run on demand (not a test):  python benchmarks/cluster.py [--cases 8] [--duration 2] [--trivial 200]

Needs the cluster extra (``pip install -e '.[cluster]'``). Prints

* cases per minute of a Berkeley sweep (``berkeley-insulator``, no
  compensator, a 2-s window of a Kanai-Tajimi record, seed 1): in this
  process, in 2 local processes, and on a loopback cluster (``dask
  scheduler`` + ``dask worker --nthreads 1``) with 1 and then 2 workers —
  the workers import vlab before they connect, so the figures exclude that;
* the overhead per case of the two paths that run cases back to back (in
  this process; 1 cluster worker), on these real cases: (time from the first
  case submitted to the last result − the cases' own wall times) / cases.
  On the cluster it holds scheduling, serialisation and transfer; in both,
  the sweep's bookkeeping (results.csv appends with fsync);
* the round trip of a trivial case (``math.sqrt``) through the scheduler
  against a call in this process, and the size of one sweep case serialised
  (it carries the ground motion).

Every path must give the same rows (checked). On a shared machine the
figures move with the load; run it twice.
"""

import argparse
import math
import os
import pickle
import statistics
import sys
import tempfile
import time

from vlab.cases import run_cases
from vlab.cluster import LoopbackCluster
from vlab.sweep import TIMING_COLUMNS, run_sweep

LAB = "berkeley-insulator"
MOTION = "synthetic:kanai-tajimi?duration=4&seed=1"


def grid(n: int) -> dict:
    freqs = [round(2.0 + 6.0 * k / max(1, n // 2 - 1), 3) for k in range(max(1, n // 2))]
    return {"support.damping_ratio": [0.01, 0.05], "support.frequency_hz": freqs}


def sweep(label: str, out: str, g: dict, duration: float, slots: int, **kw) -> list:
    """One sweep; cases/min over the whole call, overhead from the case engine's own span."""
    span = []
    t0 = time.perf_counter()
    rows = run_sweep(LAB, g, out_dir=out, motion=MOTION, duration=duration, seed=1,
                     compensator="none", progress=lambda p: span.append(p.elapsed_s), **kw)
    wall = time.perf_counter() - t0
    n = len(rows)
    own = sum(r["case_wall_s"] for r in rows)
    line = (f"{label:<28} {n} cases in {wall:6.1f} s = {60 * n / wall:5.1f} cases/min "
            f"(a case's own time {own / n:5.2f} s)")
    if slots == 1:           # cases back to back: what is not a case is the path's overhead
        line += f"; overhead {1e3 * (span[-1] - own) / n:6.1f} ms/case"
    print(line)
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def trivial(label: str, n: int, **kw) -> float:
    t0 = time.perf_counter()
    out = run_cases(math.sqrt, [float(k) for k in range(n)], **kw)
    wall = time.perf_counter() - t0
    assert all(o.ok for o in out)
    print(f"{label:<30} {n} trivial cases in {wall:6.2f} s = {1e3 * wall / n:7.2f} ms/case")
    return wall / n


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=8, help="sweep cases (even; default 8)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per case")
    ap.add_argument("--trivial", type=int, default=200, help="trivial cases for the round trip")
    a = ap.parse_args()
    g = grid(a.cases)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} "
          "(shared with other users: the figures move with it)")
    with tempfile.TemporaryDirectory(prefix="vlab-bench-") as tmp:
        ref = sweep("in this process", f"{tmp}/a", g, a.duration, 1, workers=1)
        same = sweep("2 local processes", f"{tmp}/b", g, a.duration, 2, workers=2)
        assert same == ref, "local processes gave other rows"
        local_trivial = trivial("trivial, in this process", a.trivial, workers=1)
        with LoopbackCluster(n_workers=1, directory=f"{tmp}/dask") as cluster:
            run_cases(math.sqrt, [1.0], scheduler=cluster.address)          # warm-up
            one = sweep("cluster, 1 worker", f"{tmp}/c", g, a.duration, 1,
                        scheduler=cluster.address)
            remote_trivial = trivial("trivial, cluster, 1 worker", a.trivial,
                                     scheduler=cluster.address)
            cluster.add_worker("w2")
            run_cases(math.sqrt, [1.0, 2.0], scheduler=cluster.address)     # warm-up
            two = sweep("cluster, 2 workers", f"{tmp}/d", g, a.duration, 2,
                        scheduler=cluster.address)
        assert one == ref and two == ref, "the cluster gave other rows"
    from vlab.labs import get_preset
    from vlab.rehearsal import prepare_motion
    mot = prepare_motion(get_preset(LAB), MOTION, None, None, a.duration, 1)
    case = (LAB, {"support.frequency_hz": 5.0}, {}, mot, "none", False, 1)
    t0 = time.perf_counter()
    blob = pickle.dumps(case)
    ser = time.perf_counter() - t0
    print(f"round trip through the scheduler: {1e3 * (remote_trivial - local_trivial):.2f} ms "
          f"per case more than a call here; one sweep case serialised: {len(blob) / 1024:.1f} kB "
          f"in {1e3 * ser:.2f} ms")
    print("rows identical on every path (timing columns aside)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
