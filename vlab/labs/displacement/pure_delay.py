"""A displacement lab's pure-delay loading system (``actuator.model = pure-delay``).

Every channel imposes its target displacement exactly, ``actuator.delay_ms``
late (linear interpolation between steps, rest before 0), and measures the
force the specimen takes (MuJoCo's inverse dynamics, as the ideal loading
system :class:`.loading.PrescribedLoading`); sensors exact. What ``vlab
stability`` assumes (:func:`.planning.stability`), for the bisection on the
full simulation that checks it. Stroke, velocity and force for the report:
the delayed displacement, its difference quotient, the measured force (no
capacities are checked: an ideal loading system has none).
"""

from __future__ import annotations

import math

import numpy as np

from vlab.params import ParamSet

from .loading import PrescribedLoading

__all__ = ["PureDelayLoading"]


class PureDelayLoading(PrescribedLoading):
    """The ideal loading system a pure delay late (module docstring).

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    dt : float
        Control step, s.
    n_steps : int
    """

    def __init__(self, lab, p: ParamSet, dt: float, n_steps: int):
        super().__init__(lab, p, dt, n_steps)
        self.dt = dt
        self.delay_steps = 1e-3 * p["actuator.delay_ms"] / dt
        m = len(self.channels)
        self.hist = np.zeros((n_steps + 2, m))
        self.prev = np.zeros(m)
        self._x = np.zeros(m)

    def columns(self) -> list[str]:
        """The ideal loading system's columns, then every channel's stroke, velocity, force."""
        return super().columns() + [f"{ch}.{q}" for ch in self.channels
                                    for q in ("stroke", "velocity", "force")]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Store the targets; impose the ones of ``t − τ``.

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        self.hist[n + 1] = targets
        j = n + 1 - self.delay_steps
        x = self._x
        if j <= 0.0:
            x[:] = 0.0
        else:
            i = int(math.floor(j))
            w = j - i
            x[:] = (1.0 - w) * self.hist[i] + w * self.hist[min(i + 1, len(self.hist) - 1)]
        super().drive(n, t, x)

    def record(self, n: int, row: np.ndarray) -> None:
        """The ideal columns (target: the channel's target now); stroke, velocity, force.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        super().record(n, row)
        c, m = self._cols, len(self.channels)
        x, f = self.specimen.history[2], self.interface
        for i in range(m):
            row[c[4 * i]] = self.hist[n + 1, i]
            k = 4 * m + 3 * i
            row[c[k]], row[c[k + 1]], row[c[k + 2]] = (abs(x[i]), abs(x[i] - self.prev[i]) / self.dt,
                                                       abs(f[i]))
        self.prev[:] = x
