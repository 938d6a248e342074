"""Cost of watching a rehearsal live: ``rehearse(live=...)`` against a plain run.

Run on demand (not a test)::

    python benchmarks/live.py [--repeat N] [--lab LAB] [--duration T]

Prints the wall time of whole ``rehearse()`` calls of the default rehearsal
(jhu-4story, its whole motion unless ``--duration``) without and with a live
stream to a web viewer on localhost (the rerun server of
:class:`vlab.live.WebViewer` receiving the stream; no browser attached, so the
cost measured is the sending side, the same for the native viewer), and with
``--record`` as well; medians over ``--repeat`` alternating runs in one warm
process. The acceptance bound is 1.3.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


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
    ap.add_argument("--duration", type=float, default=None)
    a = ap.parse_args(argv)
    from vlab.live import LiveStream
    from vlab.rehearsal import rehearse

    kw = {"lab": a.lab, "duration": a.duration, "seed": 1}
    stream = LiveStream("web")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            rrd = str(Path(tmp) / "live.rrd")
            rehearse(**dict(kw, duration=1.0), live=stream)  # warm-up: imports, rerun init
            plain, lived, lived_rec, loop_p, loop_l, blocks = [], [], [], [], [], []
            for _ in range(a.repeat):
                t0 = time.perf_counter()
                r0 = rehearse(**kw)
                t1 = time.perf_counter()
                r1 = rehearse(**kw, live=stream)
                t2 = time.perf_counter()
                blocks.append(stream.blocks)
                rehearse(**kw, live=stream, record=rrd)
                t3 = time.perf_counter()
                plain.append(t1 - t0)
                lived.append(t2 - t1)
                lived_rec.append(t3 - t2)
                loop_p.append(r0.report["timing"]["wall_s"])
                loop_l.append(r1.report["timing"]["wall_s"])
            p, lv, lr = (statistics.median(x) for x in (plain, lived, lived_rec))
            print(f"{a.lab}: {r0.report['timing']['simulated_s']:.1f} s simulated; "
                  f"{statistics.median(blocks):.0f} live blocks per run")
            print(f"plain {p:6.2f} s   live {lv:6.2f} s (ratio {lv / p:.2f})   "
                  f"live+record {lr:6.2f} s (ratio {lr / p:.2f})")
            print(f"loop alone: plain {statistics.median(loop_p):.2f} s, live "
                  f"{statistics.median(loop_l):.2f} s (ratio "
                  f"{statistics.median(loop_l) / statistics.median(loop_p):.2f})")
    finally:
        stream.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
