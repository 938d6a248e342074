"""The physical half of a test: a compiled MuJoCo model stepped at the physics rate.

A :class:`Specimen` owns the ``MjModel``/``MjData`` pair of one lab's physical
substructure together with its loading-system hardware (table platform,
actuator rams, load cells), and advances it by the physics substeps of one
control step. It watches MuJoCo's divergence warnings: MuJoCo resets an
unstable simulation by itself and only bumps ``data.warning``; vlab turns that
into an interlock instead.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vlab import jit, mjcf
from vlab.jit import mj_forward, mj_step, mj_step2
from vlab.errors import InputError


def substeps_per_control_step(dt_control: float, dt_physics: float) -> int:
    """Number of physics steps in one control step; raise unless it divides exactly.

    Parameters
    ----------
    dt_control : float
        Control (loop) step, s.
    dt_physics : float
        MuJoCo physics step, s.
    """
    if not (dt_physics > 0 and math.isfinite(dt_physics)):
        raise InputError(f"physics step {dt_physics!r} s must be a positive number of seconds")
    if dt_physics > dt_control * (1 + 1e-9):
        raise InputError(f"physics step {dt_physics:g} s is longer than the control step "
                         f"{dt_control:g} s; it must divide the control step")
    ratio = dt_control / dt_physics
    n = int(round(ratio))
    if abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise InputError(f"physics step {dt_physics:g} s does not divide the control step "
                         f"{dt_control:g} s (ratio {ratio:.6g}); use "
                         f"{dt_control / max(1, math.floor(ratio)):.6g} s or "
                         f"{dt_control / math.ceil(ratio):.6g} s")
    return n


class DivergenceError(RuntimeError):
    """MuJoCo reported an unstable simulation (bad accelerations) or a NaN state."""


class Specimen:
    """A compiled MuJoCo model of the physical half, stepped in control-step blocks.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model as built by a preset (kept for ``export-mjcf``).
    dt_control : float
        Control step, s.
    dt_physics : float
        Physics step, s; must divide ``dt_control``.
    integrator : str
        ``"implicitfast"`` (default: stable with the stiff oil columns and the
        actuators' velocity feedback; first order), ``"rk4"`` (fourth order,
        for models of springs and dashpots alone, e.g. an ideal loading system) or
        ``"euler"`` (semi-implicit Euler, exact in the damping of multi-joint
        tendons, which the implicit integrators only approximate).
    """

    def __init__(self, spec: mujoco.MjSpec, dt_control: float, dt_physics: float,
                 integrator: str = "implicitfast"):
        self.nsub = substeps_per_control_step(dt_control, dt_physics)
        spec.option.timestep = dt_control / self.nsub
        spec.option.integrator = {"implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                                  "rk4": mujoco.mjtIntegrator.mjINT_RK4,
                                  "euler": mujoco.mjtIntegrator.mjINT_EULER}[integrator]
        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.ctrl = self.data.ctrl
        self.sensordata = self.data.sensordata
        self.act = self.data.act
        self.actuator_force = self.data.actuator_force
        self._badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
        self._warning = self.data.warning
        self.reset()
        #: what the compiled kernels take for this specimen (:func:`advance_kernel`)
        self.kernel = (jit.address(self.model), jit.address(self.data), self.nsub,
                       _badqacc_counter(self.data), self.data.qpos, self.data.qvel)

    def reset(self) -> None:
        """Put the model at rest at its reference configuration."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated time of the physical half, s."""
        return float(self.data.time)

    def advance(self) -> None:
        """Advance one control step (``nsub`` physics steps); :meth:`sense` refreshes the sensors.

        Raises
        ------
        DivergenceError
            When MuJoCo flagged bad accelerations or the state is not finite.
        """
        m, d = self.model, self.data
        before = self._warning[self._badqacc].number
        mujoco.mj_step(m, d, self.nsub)
        if self._warning[self._badqacc].number != before or not math.isfinite(d.qpos[0] + d.qvel[0]):
            raise DivergenceError(self.divergence_message())

    def sense(self) -> None:
        """Recompute accelerations and sensors at the current state and inputs.

        After ``mj_step`` the sensor values belong to the start of the last
        substep; this makes them those of the end of the control step.
        """
        mujoco.mj_forward(self.model, self.data)

    def divergence_message(self) -> str:
        """Why :meth:`advance` stopped (the text of its :class:`DivergenceError`)."""
        return f"MuJoCo reported an unstable simulation at t={self.data.time:.3f} s"

    def sensor_index(self, name: str) -> int:
        """Index of the first value of sensor ``name`` in ``data.sensordata``."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0:
            raise KeyError(f"no sensor {name!r} in the physical model")
        return int(self.model.sensor_adr[sid])

    def actuator_index(self, name: str) -> int:
        """Index of actuator ``name`` in ``data.ctrl``."""
        aid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if aid < 0:
            raise KeyError(f"no actuator {name!r} in the physical model")
        return int(aid)

    def to_xml(self) -> str:
        """The model as MJCF text (well-formed XML, loadable by ``python -m mujoco.viewer``)."""
        return mjcf.to_xml(self.spec)

    def state(self) -> np.ndarray:
        """A copy of (qpos, qvel, act), for tests."""
        d = self.data
        return np.concatenate([d.qpos, d.qvel, d.act])


def _badqacc_counter(data: mujoco.MjData) -> np.ndarray:
    """``data.warning[mjWARN_BADQACC].number`` as a one-element int array (a view), for kernels.

    ``mjData.warning`` follows ``solver_fwdinv[2]`` in the C struct (mjdata.h);
    the bindings expose the latter as an array view, which gives the address.
    Checked with a sentinel; a zero array (never bumped) if the layout differs.
    """
    k = int(mujoco.mjtWarning.mjWARN_BADQACC)
    view = jit.int_view(data.solver_fwdinv.ctypes.data + data.solver_fwdinv.nbytes + 8 * k + 4, 1)
    saved = data.warning[k].number
    data.warning[k].number = 0x5A17
    ok = int(view[0]) == 0x5A17
    data.warning[k].number = saved
    return view if ok else np.zeros(1, dtype=np.intc)


@jit.njit
def advance_kernel(specimen) -> bool:
    """:meth:`Specimen.advance` in compiled code: ``nsub`` MuJoCo steps; False if it diverged.

    Parameters
    ----------
    specimen : tuple
        :attr:`Specimen.kernel`.
    """
    m, d, nsub, badqacc, qpos, qvel = specimen
    before = badqacc[0]
    for _ in range(nsub):
        mj_step(m, d)
    return badqacc[0] == before and math.isfinite(qpos[0] + qvel[0])


@jit.njit
def advance_sensed_kernel(specimen) -> bool:
    """:func:`advance_kernel` right after :func:`sense_kernel`, with only inputs changed since.

    ``mj_forward`` has already done the first substep's position and velocity
    stages at this state (``mj_step`` = ``mj_step1`` + ``mj_step2``), so the first
    substep is ``mj_step2`` alone: the same numbers, one position stage less per
    control step. Valid when nothing but ``ctrl`` and applied forces changed
    since the sensing, and for MuJoCo's Euler and implicit integrators (not RK4).

    Parameters
    ----------
    specimen : tuple
        :attr:`Specimen.kernel`.
    """
    m, d, nsub, badqacc, qpos, qvel = specimen
    before = badqacc[0]
    mj_step2(m, d)
    for _ in range(nsub - 1):
        mj_step(m, d)
    return badqacc[0] == before and math.isfinite(qpos[0] + qvel[0])


@jit.njit
def sense_kernel(specimen) -> None:
    """:meth:`Specimen.sense` in compiled code (``mj_forward``)."""
    mj_forward(specimen[0], specimen[1])
