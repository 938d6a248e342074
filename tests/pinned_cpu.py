"""Run a test helper in a child process on pinned CPU paths, for fixtures recorded to the bit.

A realistic rehearsal quantises its sensors. Another CPU's BLAS kernels change
the motion's preprocessing in its last bits (1e-12 m/s²), and that flips an A/D
count now and then; one flip moves acceleration peaks and forces by up to a few
% (ub-3story's table force 177 → 182 N, measured between OpenBLAS's Sandybridge
and Haswell kernels on one machine). A fixture of a realistic run recorded on
one machine therefore cannot be compared to 1e-9 on another. Such fixtures are
recorded and compared on code paths every x86-64 machine with AVX2 runs alike:
OpenBLAS's Haswell kernels, NumPy's loops up to AVX2 (not its AVX-512 ones) and
Numba's code generated for Haswell, set in the environment of a child process
(they are read when NumPy and Numba load). Off x86-64 the child runs on the
machine's own paths.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
PINNED_CPU = {"OPENBLAS_CORETYPE": "Haswell",
              "NPY_ENABLE_CPU_FEATURES": "SSE SSE2 SSE3 SSSE3 SSE41 POPCNT SSE42 AVX F16C FMA3 AVX2",
              "NUMBA_CPU_NAME": "haswell"}


def call_pinned(folder: Path, module: str, function: str, *args):
    """``module.function(*args)`` (a module in ``folder``) in a pinned child; its JSON result."""
    env = dict(os.environ)
    if platform.machine().lower() in ("x86_64", "amd64"):
        env.update(PINNED_CPU)
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); "
            f"from {module} import {function} as f; "
            "print(json.dumps(f(*json.loads(sys.argv[2]))))")
    out = subprocess.run([sys.executable, "-c", code, str(folder), json.dumps(args)], env=env,
                         check=True, capture_output=True, text=True, cwd=ROOT)
    return json.loads(out.stdout.splitlines()[-1])


def git_commit() -> str:
    """The commit a fixture is recorded at."""
    return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True, cwd=ROOT).stdout.strip()
