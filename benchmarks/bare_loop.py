"""The rehearsal loop against the bare MuJoCo loop of its own model, every preset.

Run on demand (not a test):  python benchmarks/bare_loop.py [--duration S] [--repeat N] [--matrix] [LAB ...]

For each preset this runs one default rehearsal (seed 1) and then, in the same
process, a *bare loop* on the very model that rehearsal compiled: per control
step it writes ``ctrl``, calls ``mj_step`` with the same number of physics
substeps and reads one sensor — nothing else. The ratio of the two loop wall
times is what vlab's Python around MuJoCo costs (the loading system, sensors,
partition, integrator, compensator, interlocks, histories). Both times are the
median over ``--repeat`` runs; the ratio is the figure of issue 15. "compiled" is
how many of the rehearsal's steps ran as compiled blocks (``vlab.hybrid.loop``).

``--matrix``: every preset × {default, each compensator the preset accepts, a
plain-Python user SISO controller, the same as a ``vlab.kernel``, a
plain-Python user MIMO controller where the lab takes one}; a compensator
without a kernel, and every plain-Python user controller, is called from the
compiled block (``vlab/controllers/kernel.py``). The ratio
is to the bare loop of the same run.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from vlab import KernelController, kernel
from vlab.labs import PRESET_IDS, get_preset
from vlab.rehearsal import rehearse


class UserLead:
    """A plain-Python SISO lead a user writes: the target advanced by the plant's delay."""

    def reset(self, plant):
        self.dt, self.tau, self.prev, self.rate = plant.dt, plant.delay_s, 0.0, 0.0

    def step(self, t, target, measured):
        self.rate = 0.9 * self.rate + 0.1 * (target - self.prev) / self.dt
        self.prev = target
        return target + self.tau * self.rate


@kernel
def lead_kernel(state, t, target, measured):
    """UserLead's arithmetic as a vlab kernel: state = [dt, tau, previous target, rate]."""
    state[3] = 0.9 * state[3] + 0.1 * (target - state[2]) / state[0]
    state[2] = target
    return target + state[1] * state[3]


class UserKernelLead(KernelController):
    """UserLead as a kernel controller (compiled, no Python in the step)."""

    kernel = lead_kernel

    def reset(self, plant):
        self.state = np.array([plant.dt, plant.delay_s, 0.0, 0.0])


def user_mimo():
    """examples/lehigh_mimo_controller.py's plain-Python MIMO controller (inverts the identified model)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    from lehigh_mimo_controller import ModelInverseMimo
    return ModelInverseMimo()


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


def measure(lab: str, duration: float, repeat: int, **kwargs) -> tuple[float, float, int, int, str]:
    loop, bare = [], []
    rehearse(lab, seed=1, duration=min(duration, 0.2), **kwargs)     # compile / load the blocks
    for _ in range(repeat):
        r = rehearse(lab, seed=1, duration=duration, **kwargs)
        nsub = round(r.report["timing"]["dt_control_s"] / r.report["timing"]["dt_physics_s"])
        loop.append(r.report["timing"]["wall_s"])
        bare.append(bare_loop_s(r.model, nsub, r.record.n))
    return (statistics.median(loop), statistics.median(bare), r.record.n,
            r.report["timing"]["compiled_steps"], r.status)


def configurations(lab: str) -> list[tuple[str, dict]]:
    """(label, rehearse keywords) of the matrix for one preset."""
    preset = get_preset(lab)
    out = [("default", {})]
    out += [(name, {"compensator": name}) for name in preset.compensators]
    out.append(("user SISO (Python)", {"compensator": UserLead()}))
    out.append(("user SISO (vlab.kernel)", {"compensator": UserKernelLead()}))
    if preset.mimo_channels:
        out.append(("user MIMO (Python)", {"compensator": user_mimo()}))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("labs", nargs="*", default=list(PRESET_IDS), help="preset ids (default: all)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3, help="runs per lab (median shown)")
    ap.add_argument("--matrix", action="store_true",
                    help="every compensator and a user SISO/MIMO controller per preset")
    a = ap.parse_args()
    print(f"{'lab':<20} {'configuration':<24} {'steps':>7} {'compiled':>9} {'loop s':>8} "
          f"{'bare s':>8} {'ratio':>6}  status")
    for lab in a.labs:
        for label, kwargs in configurations(lab) if a.matrix else [("default", {})]:
            try:
                loop, bare, steps, compiled, status = measure(lab, a.duration, a.repeat, **kwargs)
            except Exception as exc:  # noqa: BLE001 - a benchmark row, not a crash
                print(f"{lab:<20} {label:<24} {type(exc).__name__}: {exc}", flush=True)
                continue
            print(f"{lab:<20} {label:<24} {steps:>7} {compiled:>9} {loop:>8.3f} {bare:>8.3f} "
                  f"{loop / bare:>6.2f}  {status}", flush=True)


if __name__ == "__main__":
    main()
