"""Actuator interlocks: stroke, velocity and force capacity, checked every step."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from vlab.jit import njit
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.specimen import Specimen


class ActuatorInterlocks:
    """Stops a test when an actuator leaves its capacity, like a lab's interlock.

    Parameters
    ----------
    specimen : Specimen
        The physical half; the actuators' piston position, velocity and
        oil-column force are read from MuJoCo.
    names : sequence of str
        MuJoCo actuator names (the loading channels' names).
    specs : sequence of HydraulicActuatorSpec
        Their capacities.
    """

    def __init__(self, specimen: Specimen, names: Sequence[str],
                 specs: Sequence[HydraulicActuatorSpec]):
        d = specimen.data
        self.length, self.velocity, self.force = d.actuator_length, d.actuator_velocity, d.actuator_force
        self.items = [(specimen.actuator_index(nm), nm, s.stroke_m, s.velocity_capacity_m_s,
                       s.force_capacity_n) for nm, s in zip(names, specs)]
        #: what :func:`actuators_within` takes
        self.kernel = (np.array([it[0] for it in self.items], dtype=np.int64),
                       np.array([it[2:] for it in self.items], dtype=float).reshape(-1, 3),
                       self.length, self.velocity, self.force)

    def check(self, t: float) -> Optional[str]:
        """The reason to stop at time ``t`` (s), or None."""
        for i, name, stroke, vel, force in self.items:
            x, v, f = self.length[i], self.velocity[i], self.force[i]
            if abs(x) > stroke:
                return f"actuator '{name}' stroke limit {stroke:g} m exceeded at t={t:.3f} s (x={x:.4g} m)"
            if abs(v) > vel:
                return f"actuator '{name}' velocity limit {vel:.3g} m/s exceeded at t={t:.3f} s (v={v:.4g} m/s)"
            if abs(f) > force:
                return f"actuator '{name}' force limit {force:.4g} N exceeded at t={t:.3f} s (F={f:.4g} N)"
        return None


@njit
def actuators_within(interlocks) -> bool:
    """True while every actuator is within stroke, velocity and force (a kernel).

    :meth:`ActuatorInterlocks.check` gives the reason when this is False.

    Parameters
    ----------
    interlocks : tuple
        :attr:`ActuatorInterlocks.kernel`.
    """
    index, limits, length, velocity, force = interlocks
    for k in range(index.size):
        i = index[k]
        if abs(length[i]) > limits[k, 0] or abs(velocity[i]) > limits[k, 1] \
                or abs(force[i]) > limits[k, 2]:
            return False
    return True


class StoreyDriftInterlock:
    """Stops a test when a storey of the physical specimen drifts beyond its limit.

    The specimen's own limit (e.g. Lehigh's frames: 1 % of the storey height,
    23 mm), checked every step like the actuators' capacities: storey ``i``'s
    drift is floor ``i``'s displacement less floor ``i − 1``'s (floor 0: the
    strong floor), read from MuJoCo's joint positions.

    Parameters
    ----------
    specimen : Specimen
        The physical half.
    joints : sequence of str
        Slide joints of the floors, bottom up (displacements relative to the ground).
    limit_m : float
        Largest allowed interstorey drift (±), m.
    """

    def __init__(self, specimen: Specimen, joints: Sequence[str], limit_m: float):
        import mujoco
        m = specimen.model
        self.qpos = specimen.data.qpos
        self.adr = [int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)])
                    for j in joints]
        self.limit = float(limit_m)
        #: what :func:`drifts_within` takes
        self.kernel = (np.array(self.adr, dtype=np.int64), self.limit, self.qpos)

    def check(self, t: float) -> Optional[str]:
        """The reason to stop at time ``t`` (s), or None."""
        below = 0.0
        q, lim = self.qpos, self.limit
        for i, a in enumerate(self.adr):
            x = q[a]
            d = x - below
            if d > lim or d < -lim:
                return (f"specimen storey {i + 1} drift limit {lim:g} m exceeded at t={t:.3f} s "
                        f"(drift={d:.4g} m)")
            below = x
        return None


@njit
def drifts_within(interlock) -> bool:
    """True while every storey is within its drift limit (a kernel; see :class:`StoreyDriftInterlock`).

    Parameters
    ----------
    interlock : tuple
        :attr:`StoreyDriftInterlock.kernel`.
    """
    adr, lim, q = interlock
    below = 0.0
    for i in range(adr.size):
        x = q[adr[i]]
        d = x - below
        if d > lim or d < -lim:
            return False
        below = x
    return True
