"""Device laws in plain Python for the tests (``[[device]] law = "tests.labs.device_laws:NAME"``)."""

from __future__ import annotations

import numpy as np


class OnOffSkyhook:
    """A semi-active on–off law: full command while the damper's force opposes its stroke velocity
    and the stroke grows (``x·v > 0``), none otherwise."""

    def reset(self, names):
        self.names = tuple(names)

    def step(self, t, stroke, velocity, force, volts):
        volts[:] = np.where(stroke * velocity > 0.0, 2.5, 0.0)


class FailsAt:
    """A law that raises after 0.1 s."""

    def step(self, t, stroke, velocity, force, volts):
        if t > 0.1:
            raise RuntimeError("lost its current driver")
        volts[:] = 1.0


class CommandsNaN:
    """A law that answers NaN after 0.05 s."""

    def step(self, t, stroke, velocity, force, volts):
        volts[:] = float("nan") if t > 0.05 else 0.0
