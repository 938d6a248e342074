"""Cost of the loop's building blocks, printed (run on demand: python benchmarks/components.py).

Timings live here rather than in the tests, which must not fail on a loaded machine.
"""

import time

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.controllers.library import COMPENSATORS, make_compensator
from vlab.hybrid.integrators import INTEGRATORS, make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import shear_building
from vlab.motion import response_spectrum


def best_of(fn, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    s3 = shear_building([70.0] * 3, [5e4] * 3, [187.0] * 3)
    for name in INTEGRATORS:
        it = make_integrator(name, s3.M, s3.C, s3.K, 1e-3)
        load = np.zeros(3)

        def run(it=it):
            for _ in range(5000):
                it.predict()
                it.commit(load)
        print(f"integrator {name:<20} {best_of(run) / 5000 * 1e6:6.2f} µs per predict+commit (3 DOF)")
    dt = 1 / 4096
    for name in COMPENSATORS:
        comp = make_compensator(name)
        comp.reset(PlantModel(dt=dt, delay_s=0.02, simulate=lambda c: np.r_[np.zeros(80), c[:-80]]))
        x = np.sin(np.arange(8192) * dt * 2 * np.pi).tolist()

        def run(comp=comp):
            y = 0.0
            for k, xt in enumerate(x):
                y = comp.step(k * dt, xt, y)
        print(f"compensator {name:<19} {best_of(run) / len(x) * 1e6:6.2f} µs per step")
    rng = np.random.default_rng(1)
    s10 = shear_building(rng.uniform(1e3, 2e3, 10), rng.uniform(1e6, 3e6, 10))
    ug = rng.normal(size=20000)
    print(f"reference simulate_linear     {best_of(lambda: simulate_linear(s10, ug, 1e-3)):6.3f} s "
          f"for 20 000 steps × 10 DOF")
    f = np.geomspace(0.1, 100.0, 200)
    print(f"response spectrum             {best_of(lambda: response_spectrum(ug, 0.005, f, 0.02)):6.3f} s "
          f"for 200 frequencies × 20 000 samples")


if __name__ == "__main__":
    main()
