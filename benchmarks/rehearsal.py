"""Speed of the RTHS loop: real-time factor and cost per control step.

Run on demand (not a test):  python benchmarks/rehearsal.py [--repeat N]

Prints, for the default jhu-4story rehearsal (realistic and ideal) and at
4096 Hz, the wall time of the hybrid loop alone, the real-time factor
(simulated s / wall s) and the cost of one control step in µs. The first run
of a configuration also pays the virtual identification of the force loop
(shown as set-up time; cached in the process afterwards).
"""

import argparse
import statistics
import time

from vlab.rehearsal import rehearse


def measure(label, repeat, **kw):
    rtf, step_us, setup = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = rehearse("jhu-4story", seed=1, **kw)
        total = time.perf_counter() - t0
        t = r.report["timing"]
        rtf.append(t["real_time_factor"])
        step_us.append(1e6 * t["wall_s"] / r.record.n)
        setup.append(total - t["wall_s"])
    print(f"{label:<34} status {r.status:<9} real-time factor {statistics.median(rtf):6.1f}×   "
          f"{statistics.median(step_us):6.1f} µs/step   (whole call incl. set-up and reference: "
          f"{statistics.median(setup) + statistics.median(step_us) * r.record.n / 1e6:5.2f} s)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (median shown)")
    a = ap.parse_args()
    measure("default (realistic, 1 kHz)", a.repeat)
    measure("uncompensated (realistic, 1 kHz)", a.repeat, compensator="none")
    measure("ideal loading (1 kHz)", a.repeat, ideal=True)
    measure("realistic, 4096 Hz", a.repeat, overrides={"loop.rate_hz": 4096})


if __name__ == "__main__":
    main()
