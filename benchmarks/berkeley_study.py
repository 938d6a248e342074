"""The 36-case Berkeley study (3 ζ × 12 f_ss, the whole 30 s motion) on one core, timed.

Run on demand (not a test):  python benchmarks/berkeley_study.py [--jit 1 0] [--out DIR]

Runs ``vlab sweep berkeley-insulator`` over the README's grid with one worker
process, once per ``VLAB_JIT`` setting asked for (1: compiled kernels, 0: the
same code interpreted), and prints the wall time of each sweep and per case.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

GRID = ["--grid", "support.damping_ratio=0.01,0.03,0.05",
        "--grid", "support.frequency_hz=1.9,2.21,2.57,2.99,3.48,4.04,4.70,5.47,6.36,7.39,8.60,10"]


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jit", nargs="+", default=["1", "0"], help="VLAB_JIT settings to time")
    ap.add_argument("--out", default=None, help="keep the sweeps here (default: a temporary folder)")
    a = ap.parse_args()
    root = a.out or tempfile.mkdtemp(prefix="vlab-berkeley-study-")
    for flag in a.jit:
        out = os.path.join(root, f"jit{flag}")
        env = dict(os.environ, VLAB_JIT=flag)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "vlab", "sweep", "berkeley-insulator", *GRID,
                               "--workers", "1", "--seed", "1", "--out", out],
                              env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        print(f"VLAB_JIT={flag}: exit {proc.returncode}, 36 cases in {wall:7.1f} s "
              f"({wall / 36:5.2f} s per case)   {out}/results.csv")


if __name__ == "__main__":
    main()
