"""The physical half of the Lehigh labs.

The DBF with its MR dampers in MuJoCo, stepped with the damper laws.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from vlab import jit
from vlab.jit import mj_forward
from vlab.devices.damper_frame import frame_forces, frame_kinematics, frame_substeps
from vlab.devices.mr_damper import N_STATE
from vlab.params import ParamSet
from vlab.specimen import DivergenceError, Specimen

from .parameters import N_DBF_FLOORS

if TYPE_CHECKING:
    from .lab import LehighLab


class DamperSpecimen(Specimen):
    """The DBF in MuJoCo with its MR dampers integrated at every physics substep (compiled).

    Each substep: the damper forces from the present strokes, velocities and
    damper states are applied as generalised forces (on the bracing DOF and,
    reversed, on the floor below), MuJoCo takes one step, and every damper
    advances its internal states with the stroke velocity at both ends of the
    substep (:meth:`MRDamper.advance`). With ``prescribed`` floors (the ideal
    loading system) the floor joints follow a cubic Hermite path between the
    start and end states of the control step given by :meth:`set_path`.

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt_control, dt_physics : float
        s.
    dampers : sequence of MRDamper
    attach : sequence of (int, int)
        For each damper: the dof of its bracing joint and of the floor below
        (−1: the strong floor).
    prescribed : sequence of int, optional
        Dofs driven kinematically (ideal loading).
    """

    def __init__(self, spec: mujoco.MjSpec, dt_control: float, dt_physics: float, dampers,
                 attach, prescribed=None):
        super().__init__(spec, dt_control, dt_physics, integrator="euler")
        self.dampers = list(dampers)
        self.attach = [(int(u), int(lo)) for u, lo in attach]
        self.h = dt_control / self.nsub
        self.qpos, self.qvel = self.data.qpos, self.data.qvel
        self.qfrc = self.data.qfrc_applied
        nd = len(self.dampers)
        self.damper_force = np.zeros(nd)
        self.damper_stroke = np.zeros(nd)
        self.damper_velocity = np.zeros(nd)
        self.prescribed = None if prescribed is None else [int(i) for i in prescribed]
        if self.prescribed is not None:
            th = np.arange(1, self.nsub + 1) / self.nsub
            self._hp = np.column_stack([2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th,
                                        -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2])
            self._hv = np.column_stack([6 * th ** 2 - 6 * th, 3 * th ** 2 - 4 * th + 1,
                                        -6 * th ** 2 + 6 * th, 3 * th ** 2 - 2 * th])
            npd = len(self.prescribed)
            self.path = np.zeros((4, npd))
        self._vel_before = np.zeros(nd)
        # the arrays of the compiled substep loop (vlab.devices.damper_frame)
        self._states = np.zeros((nd, N_STATE))
        for j, dmp in enumerate(self.dampers):
            dmp.bind_state(self._states[j])
        self._consts = np.array([dmp.const for dmp in self.dampers]).reshape(nd, -1)
        self._up = np.array([u for u, _ in self.attach], dtype=np.int64)
        self._lo = np.array([lo for _, lo in self.attach], dtype=np.int64)
        if self.prescribed is None:
            self._presc, self._kp, self._kv = (np.zeros(0, np.int64), np.zeros((self.nsub, 4)),
                                               np.zeros((self.nsub, 4)))
            self.path = np.zeros((4, 0))
        else:
            self._presc, self._kp, self._kv = np.array(self.prescribed, np.int64), self._hp, self._hv
        self._m, self._d = jit.address(self.model), jit.address(self.data)
        #: what :func:`damper_specimen_advance` and :func:`damper_specimen_sense` take
        self.frame_kernel = (self._m, self._d, self.nsub, self.h, self.qpos, self.qvel, self.qfrc,
                             self._up, self._lo, self._states, self._consts, self.damper_stroke,
                             self.damper_velocity, self.damper_force, self._vel_before,
                             self._presc, self._kp, self._kv, self.path, self.kernel[3])

    def reset(self) -> None:
        """At rest, dampers at rest."""
        super().reset()
        for d in getattr(self, "dampers", []):
            d.reset()

    def set_path(self, x0, v0, x1, v1) -> None:
        """Start and end positions (m) and velocities (m/s) of the prescribed dofs for the next step."""
        path = self.path
        path[0], path[1], path[2], path[3] = x0, v0, x1, v1

    def _kinematics(self) -> None:
        frame_kinematics(self.qpos, self.qvel, self._up, self._lo, self.damper_stroke,
                         self.damper_velocity)

    def apply_damper_forces(self) -> None:
        """Damper forces of the present state into ``qfrc_applied``."""
        frame_forces(self.qpos, self.qvel, self.qfrc, self._up, self._lo, self._states,
                     self._consts, self.damper_stroke, self.damper_velocity, self.damper_force)

    def advance(self) -> None:
        """One control step of substeps: dampers, MuJoCo, dampers' internal states.

        All substeps run in one compiled call (:func:`vlab.devices.damper_frame.frame_substeps`).
        """
        d = self.data
        before = self._warning[self._badqacc].number
        frame_substeps(self._m, self._d, self.nsub, self.h, self.qpos, self.qvel, self.qfrc,
                       self._up, self._lo, self._states, self._consts, self.damper_stroke,
                       self.damper_velocity, self.damper_force, self._vel_before, self._presc,
                       self._kp, self._kv, self.path)
        if self._warning[self._badqacc].number != before or not math.isfinite(d.qpos[0] + d.qvel[0]):
            raise DivergenceError(f"MuJoCo reported an unstable simulation at t={d.time:.3f} s")

    def sense(self) -> None:
        """Damper forces at the end state, then ``mj_forward`` (sensors, passive forces)."""
        self.apply_damper_forces()
        mujoco.mj_forward(self.model, self.data)


@jit.njit
def damper_specimen_advance(frame) -> bool:
    """:meth:`DamperSpecimen.advance` in compiled code; False if MuJoCo diverged.

    Parameters
    ----------
    frame : tuple
        :attr:`DamperSpecimen.frame_kernel`.
    """
    (m, d, nsub, h, qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity, force,
     velocity_before, prescribed, kp, kv, path, badqacc) = frame
    before = badqacc[0]
    frame_substeps(m, d, nsub, h, qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity,
                   force, velocity_before, prescribed, kp, kv, path)
    return badqacc[0] == before and math.isfinite(qpos[0] + qvel[0])


@jit.njit
def damper_specimen_sense(frame) -> None:
    """:meth:`DamperSpecimen.sense` in compiled code: damper forces, then ``mj_forward``.

    Parameters
    ----------
    frame : tuple
        :attr:`DamperSpecimen.frame_kernel`.
    """
    (m, d, _nsub, _h, qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity, force,
     _vb, _presc, _kp, _kv, _path, _badqacc) = frame
    frame_forces(qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity, force)
    mj_forward(m, d)


def _dofs(model: mujoco.MjModel, names) -> list[int]:
    return [int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, nm)]) for nm in names]


def _make_specimen(lab: LehighLab, p: ParamSet, ideal: bool, dt: float | None = None,
                   dtp: float | None = None, kinematic: bool | None = None) -> DamperSpecimen:
    """The DBF specimen; ``ideal`` omits the actuators, ``kinematic`` (default: ``ideal``)
    drives the floors along a prescribed path."""
    dtc, dtph = lab.loop_steps(p)
    dt = dtc if dt is None else dt
    dtp = dtph if dtp is None else dtp
    spec = lab.build_physical(p, ideal=ideal)
    dampers = [lab.damper(p) for _ in lab.case.damper_floors]
    model = spec.compile()
    attach = []
    for fl in lab.case.damper_floors:
        up = _dofs(model, [f"brace{fl}"])[0]
        lo = _dofs(model, [f"floor{fl - 1}"])[0] if fl > 1 else -1
        attach.append((up, lo))
    floors = _dofs(model, [f"floor{i}" for i in range(1, N_DBF_FLOORS + 1)])
    kinematic = ideal if kinematic is None else kinematic
    sp = DamperSpecimen(spec, dt, dtp, dampers, attach, prescribed=floors if kinematic else None)
    sp.floor_dofs = floors
    return sp


def _advance_with_extra(sp: DamperSpecimen, dof: int, force: float) -> None:
    """Advance one step with an extra generalised force on ``dof`` (added at every substep)."""
    m, d = sp.model, sp.data
    vb = sp._vel_before
    for _ in range(sp.nsub):
        sp.apply_damper_forces()
        d.qfrc_applied[dof] += force
        vb[:] = sp.damper_velocity
        mujoco.mj_step(m, d)
        sp._kinematics()
        for j, dmp in enumerate(sp.dampers):
            dmp.advance(vb[j], sp.damper_velocity[j], sp.h)
