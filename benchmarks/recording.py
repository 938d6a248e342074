"""Cost of writing a rerun recording: recorded against unrecorded rehearsals.

Run on demand (not a test)::

    python benchmarks/recording.py [--repeat N] [--lab LAB] [--ideal]

Prints the wall time of whole ``rehearse()`` calls of the default rehearsal
(default 20 s jhu-4story run) without and with ``record=FILE.rrd``, and their
ratio; the acceptance bound is 1.5. Two settings are measured:

* *fresh process* — each call in its own Python process, as ``vlab rehearse``
  and ``vlab rehearse --record FILE.rrd`` run from the shell; the recorded run
  also pays the import of rerun and its first-use initialisation;
* *warm process* — both calls repeated in one process after a warm-up, so the
  ratio shows the cost of :func:`vlab.recording.write_recording` itself.

Medians over ``--repeat`` runs (alternating, so a busy machine hurts both).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time
t0 = time.perf_counter()
from vlab.rehearsal import rehearse
kw = json.loads(sys.argv[1])
r = rehearse(**kw)
print(json.dumps({"wall": time.perf_counter() - t0, "status": r.status,
                  "simulated": r.report["timing"]["simulated_s"],
                  "record_s": r.report["timing"].get("record_s")}))
"""


def fresh(kw: dict) -> dict:
    """One rehearsal in a new Python process; its wall time including imports."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(kw)], capture_output=True,
                         text=True, check=True, env=env, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def warm(kw: dict, rrd: str, repeat: int) -> tuple[list, list, list]:
    """Unrecorded and recorded calls alternating in this process, after a warm-up."""
    sys.path.insert(0, str(ROOT))
    from vlab.rehearsal import rehearse

    rehearse(**dict(kw, record=rrd))  # warm-up: imports, caches, rerun initialisation
    plain, recorded, write = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        rehearse(**kw)
        t1 = time.perf_counter()
        r = rehearse(**dict(kw, record=rrd))
        t2 = time.perf_counter()
        plain.append(t1 - t0)
        recorded.append(t2 - t1)
        write.append(r.report["timing"]["record_s"])
    return plain, recorded, write


def main(argv=None) -> int:
    """Run the benchmark and print the table.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--lab", default="jhu-4story")
    ap.add_argument("--ideal", action="store_true")
    a = ap.parse_args(argv)
    kw = {"lab": a.lab, "ideal": a.ideal}
    with tempfile.TemporaryDirectory() as tmp:
        rrd = str(Path(tmp) / "bench.rrd")
        p_runs, r_runs = [], []
        for _ in range(a.repeat):
            p_runs.append(fresh(kw))
            r_runs.append(fresh(dict(kw, record=rrd)))
        size = Path(rrd).stat().st_size
        p = statistics.median(x["wall"] for x in p_runs)
        r = statistics.median(x["wall"] for x in r_runs)
        w = statistics.median(x["record_s"] for x in r_runs)
        print(f"{a.lab}{' (ideal)' if a.ideal else ''}: status {p_runs[-1]['status']}, "
              f"{p_runs[-1]['simulated']:.1f} s simulated, recording {size / 1e6:.1f} MB")
        print(f"fresh process  unrecorded {p:6.2f} s   recorded {r:6.2f} s   "
              f"(write_recording {w:.2f} s)   ratio {r / p:.2f}")
        wp, wr, ww = warm(kw, rrd, a.repeat)
        p, r, w = statistics.median(wp), statistics.median(wr), statistics.median(ww)
        print(f"warm process   unrecorded {p:6.2f} s   recorded {r:6.2f} s   "
              f"(write_recording {w:.2f} s)   ratio {r / p:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
