"""Per-step cost of the fault, watchdog and stop-signal machinery of the RTHS loop.

Run on demand (not a test):  python benchmarks/guards.py

Measures (CPU time, not wall time), in isolation from MuJoCo (so that a loaded machine does not drown
the figure): the three per-step checks the loop gained (next fault step,
watchdog step mask, stop flag), and one watchdog check (done every
CHECK_EVERY steps) on a six-channel sensor array and two valves — the size of
jhu-4story. Compare with the µs per step of ``benchmarks/rehearsal.py``.
"""

import time
from types import SimpleNamespace

import numpy as np

from vlab.interrupt import STOP
from vlab.loading.sensors import Sensor
from vlab.watchdogs import CHECK_EVERY, Watchdogs


def per_step_guards(n=2_000_000):
    stop, next_fault, mask, reason = STOP, -1, CHECK_EVERY - 1, None
    t0 = time.process_time()
    for k in range(n):
        pass
    empty = time.process_time() - t0
    t0 = time.process_time()
    for k in range(n):
        if k == next_fault:
            pass
        if reason is None and (k & mask) == mask:
            pass
        if stop.requested:
            break
    return (time.process_time() - t0 - empty) / n


def watchdog_check(n=200_000):
    sensors = [Sensor(f"s{i}", "x", noise_rms=1e-3, resolution=1e-5) for i in range(6)]
    rng = np.random.default_rng(0)
    arr = SimpleNamespace(sensors=sensors, names=[s.name for s in sensors],
                          _noise=rng.standard_normal((10, 6)), values=np.zeros(6))
    valves = [("table", SimpleNamespace(spool=0.1)), ("force", SimpleNamespace(spool=-0.2))]
    w = Watchdogs([arr], valves, 1e-3)
    t0 = time.process_time()
    for k in range(n):
        arr.values[0] = k  # a live channel
        w.check(1.0)
    return (time.process_time() - t0) / n


def main():
    g = per_step_guards()
    w = watchdog_check()
    print(f"per-step checks (fault step, watchdog mask, stop flag): {1e9 * g:6.1f} ns/step")
    print(f"one watchdog check (6 sensors, 2 valves):               {1e6 * w:6.2f} µs "
          f"= {1e6 * w / CHECK_EVERY:5.2f} µs/step (every {CHECK_EVERY} steps)")


if __name__ == "__main__":
    main()
