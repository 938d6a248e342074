"""The table–force interaction step test of seed 001 (Fig. 3), on the virtual lab.

The shake table steps its displacement while the force actuator is told to
hold zero force on the specimen it shares with the table. Without the
decoupling controller C_D the table's push shows up in the load cell; with it,
the force valve moves the ram with the floor and the force stays near zero
(seed: 425 N → 4 N). Both the measured load-cell force (with the sensor's
0.5 N RMS noise) and the physical force in the load cell are printed.

Run it:  python examples/jhu_interaction_step.py [--step-mm 5] [--plot step.png]
"""

import argparse

import numpy as np

from vlab.labs import jhu_4story as jhu
from vlab.params import ParamSet


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--step-mm", type=float, default=5.0, help="table displacement step, mm (default 5)")
    ap.add_argument("--plot", metavar="FILE.png", help="also plot both force histories")
    a = ap.parse_args()
    lab = jhu.shipped_lab()
    p = ParamSet(lab.PARAMS)
    print("identifying the set-up and designing C_f and C_D (cached after the first run) …")
    runs = {cd: jhu.interaction_step_test(lab, p, decoupling=cd, step_m=a.step_mm * 1e-3)
            for cd in (False, True)}
    off, on = runs[False], runs[True]
    print(f"table step {a.step_mm:g} mm, zero force reference: peak load-cell force, N")
    print(f"  {'':<22}{'without C_D':>12}{'with C_D':>10}{'reduction':>11}")
    for label, w, c in (("measured (with noise)", off.peak_measured_n, on.peak_measured_n),
                        ("physical", off.peak_physical_n, on.peak_physical_n)):
        print(f"  {label:<22}{w:12.1f}{c:10.2f}{100 * (1 - c / w):10.2f} %")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        dt, _ = lab.loop_steps(p)
        t = 0.1 + dt * np.arange(len(off.measured_n))
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(t, off.measured_n, label="without C_D")
        ax.plot(t, on.measured_n, label="with C_D")
        ax.set(xlabel="time, s", ylabel="load-cell force, N",
               title=f"jhu-4story: {a.step_mm:g} mm table step, zero force reference")
        ax.legend()
        fig.tight_layout()
        fig.savefig(a.plot, dpi=120)
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
