"""A shake-table lab's pure-delay loading system: the ideal one, a pure delay late.

``table.model = pure-delay`` (``table.delay_ms``): the table reproduces its
target exactly, τ late — the acceleration imposed on the specimen over a
step is the ideal table's of ``t − τ`` (its mean over the step and its end
value, linear interpolation between steps, rest before 0). With a force
channel, ``CH.model = pure-delay`` (``CH.delay_ms``) applies the force
target τ late on the top floor (the table then also pure-delay: set
``table.delay_ms = 0`` for an ideal one). Sensors are exact. It is what
``vlab stability`` assumes, for the bisection on the full simulation that
checks its prediction (:mod:`.stability`). No capacities are checked (an
ideal loading system has none); the report's stroke, velocity and force are
the kinematic ones: the delayed displacement target, its difference
quotient, and the rigid mass on the table times its acceleration plus the
storeys' masses times their floors' accelerations (the force channel: the
top floor's absolute position and the force it applies).
"""

from __future__ import annotations


import numpy as np

from vlab.loading.delay import delayed
from vlab.errors import InputError
from vlab.params import Param, ParamSet

from .loading import IdealLoading

__all__ = ["delay_params", "pure_delay", "PureDelayLoading"]

MODELS_TABLE = ("servo-hydraulic", "pure-delay")
MODELS_FORCE = ("force-control", "pure-delay")


def delay_params(force_channel) -> tuple[Param, ...]:
    """The switches of the pure-delay loading system (``table.model``, ``table.delay_ms`` …).

    Parameters
    ----------
    force_channel : str or None
        The force actuator's name.
    """
    out = (Param("table.model", "servo-hydraulic", "-",
                 "table loading model: servo-hydraulic (the file's oil column under its "
                 "servo-controller) or pure-delay (an ideal table, table.delay_ms late)",
                 choices=MODELS_TABLE),
           Param("table.delay_ms", 0.0, "ms", "delay of the pure-delay table", minimum=0.0,
                 maximum=1000.0))
    if force_channel:
        c = force_channel
        out += (Param(f"{c}.model", "force-control", "-",
                      "force actuator model: force-control (its oil column under the force "
                      f"loop) or pure-delay (the force target applied exactly, {c}.delay_ms "
                      "late; needs table.model=pure-delay)", choices=MODELS_FORCE),
                Param(f"{c}.delay_ms", 0.0, "ms", "delay of the pure-delay force actuator",
                      minimum=0.0, maximum=1000.0))
    return out


def pure_delay(lab, p: ParamSet) -> bool:
    """Whether the run's loading system is the pure-delay one (and the switches agree).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    Raises
    ------
    InputError
        A pure-delay force actuator on a servo-hydraulic table.
    """
    table = p["table.model"] == "pure-delay"
    c = lab.force_channel
    if c and p[f"{c}.model"] == "pure-delay" and not table:
        raise InputError(f"{c}.model=pure-delay needs table.model=pure-delay (an ideal table "
                         f"with table.delay_ms=0 ms, or a delayed one); allowed: both "
                         f"pure-delay, or {c}.model=force-control")
    return table


class PureDelayLoading(IdealLoading):
    """The ideal loading system a pure delay late (module docstring).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    partition : object
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s².
    n_steps : int
    """

    def __init__(self, lab, p: ParamSet, partition, ground_acc: np.ndarray, n_steps: int):
        super().__init__(lab, p, partition, ground_acc, n_steps)
        dt = lab.loop_steps(p)[0]
        self.d_table = 1e-3 * p["table.delay_ms"] / dt
        c = lab.force_channel
        self.d_force = (1e-3 * p[f"{c}.delay_ms"] / dt
                        if c and p[f"{c}.model"] == "pure-delay" else 0.0)
        self.hist = np.zeros((n_steps + 2, 4))        # mean acc, end acc, disp target, force
        self.dt = dt
        # the table's force: m_table·a + Σ factor·(DAQ channel) (:meth:`.seed.SeedAnalysis.table_inertia`)
        m_table, terms = lab.analysis.table_inertia(lab, p)
        self.m_table = float(m_table)
        self.m_floors = np.array([float(f) for _, f in terms])
        self.i_inertia = np.array([self.sensors.index(name) for name, _ in terms], dtype=np.int64)
        #: stroke, velocity, force of the table; the force channel's
        self.kin = np.zeros(6)

    def columns(self) -> list[str]:
        """Record columns: the ideal loading system's, then the kinematic stroke, velocity, force."""
        cols = super().columns() + ["table.stroke", "table.velocity", "table.force"]
        if self.force:
            cols += [f"{self.channel}.stroke", f"{self.channel}.velocity", f"{self.channel}.force"]
        return cols

    def record(self, n: int, row: np.ndarray) -> None:
        """The ideal loading system's columns, then the kinematic stroke, velocity and force.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        super().record(n, row)
        c, k, s = self._cols, self.kin, self.sig
        base = len(self._cols) - (6 if self.force else 3)
        x_prev = k[0]
        k[0] = s[2]
        acc = self.sensors.values[self.i_inertia]
        row[c[base]], row[c[base + 1]] = abs(k[0]), abs((k[0] - x_prev) / self.dt)
        row[c[base + 2]] = abs(self.m_table * s[1] + float(self.m_floors @ acc))
        if self.force:
            top = k[0] + float(np.sum(self.specimen.data.qpos[self.floors.qadr]))
            top_prev, k[3] = k[3], top
            row[c[base + 3]], row[c[base + 4]] = abs(top), abs((top - top_prev) / self.dt)
            row[c[base + 5]] = abs(s[4])

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """The ideal step, stored; the delayed one imposed.

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        super().drive(n, t, targets)
        s, h = self.sig, self.hist
        h[n + 1, :3] = s[0], s[1], s[2]
        jt = n + 1 - self.d_table
        s[0], s[1], s[2] = delayed(self.hist, jt, 0), delayed(self.hist, jt, 1), delayed(self.hist, jt, 2)
        self.gravity[0] = -s[0]
        if self.force:
            h[n + 1, 3] = targets[1]
            jf = n + 1 - self.d_force
            s[4] = delayed(self.hist, jf, 3)
            s[3] = delayed(self.hist, jf - 1.0, 3)
            self.xfrc[0] = 0.5 * (s[3] + s[4])

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.ideal_compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .ideal_compiled import block
        return block(self, partition, rows, qpos, watchdogs, delay=True)

