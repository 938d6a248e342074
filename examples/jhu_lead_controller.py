"""A user-written force compensator for jhu-4story, validated on the virtual lab.

The force loop of jhu-4story lags its target by a few milliseconds. This
controller advances the target by that lag with a first-order lead filter,

    command = target + τ̂ · d(target)/dt   (filtered),

whose τ̂ is the equivalent delay the lab hands to every compensator
(``plant.delay_s``, from the force loop identified on the virtual set-up).

Run it:  python examples/jhu_lead_controller.py
Test it: pytest examples/
"""

import math

import vlab


class LeadCompensator(vlab.Compensator):
    """Feed-forward lead: the target plus τ̂ times its filtered rate.

    Parameters
    ----------
    filter_hz : float
        Corner of the first-order filter on the target's rate, Hz.
    """

    name = "lead"
    summary = "first-order lead by the loop's equivalent delay"

    def __init__(self, filter_hz: float = 40.0):
        self.filter_hz = filter_hz

    def reset(self, plant):
        """Take the loop step and the channel's equivalent delay."""
        self.dt = plant.dt
        self.tau = plant.delay_s
        self.a = math.exp(-2 * math.pi * self.filter_hz * plant.dt)
        self.rate = 0.0
        self.previous = 0.0

    def step(self, t, target, measured):
        """Command = target + τ̂ · filtered rate of the target."""
        self.rate = self.a * self.rate + (1 - self.a) * (target - self.previous) / self.dt
        self.previous = target
        return target + self.tau * self.rate


if __name__ == "__main__":
    lab = vlab.load_lab("jhu-4story")
    for label, comp in (("none", "none"), ("lead (this example)", LeadCompensator())):
        r = lab.rehearse(compensator=comp, duration=10, seed=1)
        tr = r.tracking["force"]
        print(f"{label:<22} force delay {tr.delay_ms:6.2f} ms, RMS error {tr.rms_error_pct:5.2f} %, "
              f"top-floor accuracy {r.accuracy['floor4.abs_acc']['rms_error_pct']:5.2f} %")
