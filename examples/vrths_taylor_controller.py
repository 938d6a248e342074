"""A user-written compensator for the vRTHS benchmark, validated on the virtual lab.

The benchmark's servo-hydraulic plant lags about 24 ms — more than the 14.6 ms
that destabilises the Case 1 partition. This controller sends the target
advanced by a second-order Taylor series in the plant's equivalent delay τ̂,

    x_c = x_t + τ̂·ẋ_t + (τ̂²/2)·ẍ_t,

with the target's rate and acceleration from filtered backward differences.
τ̂ is what the lab hands to every compensator (``plant.delay_s``, identified
on the virtual set-up). It is the fixed-gain cousin of the adaptive time
series compensator (``--compensator ats``).

Run it:  python examples/vrths_taylor_controller.py
Test it: pytest examples/
"""

import math

import vlab


class TaylorCompensator:
    """Advance the target by ``τ̂`` with a second-order Taylor series.

    Parameters
    ----------
    filter_hz : float
        Corner of the first-order filters on the target's derivatives, Hz.
    """

    name = "taylor"

    def __init__(self, filter_hz: float = 20.0):
        self.filter_hz = filter_hz

    def reset(self, plant):
        """Take the loop step and the plant's equivalent delay."""
        self.dt, self.tau = plant.dt, plant.delay_s
        self.a = math.exp(-2 * math.pi * self.filter_hz * plant.dt)
        self.x_prev = self.v = self.v_prev = self.acc = 0.0

    def step(self, t, target, measured):
        """Command = target + τ̂·rate + τ̂²/2·acceleration."""
        a, dt = self.a, self.dt
        self.v = a * self.v + (1 - a) * (target - self.x_prev) / dt
        self.acc = a * self.acc + (1 - a) * (self.v - self.v_prev) / dt
        self.x_prev, self.v_prev = target, self.v
        return target + self.tau * self.v + 0.5 * self.tau ** 2 * self.acc


if __name__ == "__main__":
    lab = vlab.load_lab("vrths-benchmark")
    for label, comp in (("ats (preset default)", "ats"), ("taylor (this example)", TaylorCompensator())):
        r = lab.rehearse(compensator=comp, duration=10, seed=1)
        b = r.report.get("benchmark", {})
        print(f"{label:<24} {r.status:<9} J1 {b.get('J1', float('nan')):6.2f} ms  "
              f"J2 {b.get('J2', float('nan')):6.2f} %  J4 {b.get('J4', float('nan')):6.2f} %")
