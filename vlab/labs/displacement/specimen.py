"""The physical specimen of a displacement lab: its MJCF, its interface coordinates, its linear model.

The specimen file is the one source of the specimen's properties. Each
channel's interface coordinate is a joint of the file or a fixed tendon (a
sum of joints with coefficients, e.g. floor 2's absolute displacement
``q₁ + q₂`` over two nested storey joints); stacked, they give the transform
``x = T q`` from the specimen's joint coordinates to the interface
coordinates. Every joint of the specimen must be driven (``T`` square and
invertible): the specimen is what the actuators impose, with no internal
degrees of freedom left free.

:func:`interface_model` linearises the file at rest
(:func:`vlab.linearisation.linearise`: joint-space mass ``mj_fullM``, joint
and tendon springs and dampers) and returns its full, coupled ``M, C, K`` in
the interface coordinates — what the reference simulation, ``vlab serve``'s
interface and the stability analysis take. A specimen that is not linear (a
hinge, a nonlinear spring …) keeps a linearised reference, and the report
says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

from vlab import mjcf
from vlab.errors import InputError
from vlab.linearisation import linearise
from vlab.specimen import Specimen

__all__ = ["load_physical", "check_specimen", "interface_transform", "interface_model",
           "SpecimenAtInterface", "ChannelSpecimen", "PrescribedSpecimen", "integrator_name",
           "lvdt_sensor", "load_cell_sensor"]

_SLIDE_HINGE = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))


def lvdt_sensor(channel) -> str:
    """The MJCF sensor vlab adds for a channel's LVDT (its interface coordinate)."""
    return f"{channel.name}.lvdt"


def load_cell_sensor(channel) -> str:
    """The MJCF sensor vlab adds for a channel's load cell (its actuator's force)."""
    return f"{channel.name}.load_cell"


def load_physical(path, channels: Sequence, dt_physics: float = 0.0) -> mujoco.MjSpec:
    """The specimen file with one LVDT and one load cell added per channel.

    Parameters
    ----------
    path : str or Path
        The MJCF file.
    channels : sequence of Channel
    dt_physics : float
        Physics step, s (0: the file's ``<option timestep>``).
    """
    spec = mjcf.load_spec(path)
    if dt_physics:
        spec.option.timestep = dt_physics
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    for ch in channels:
        spec.add_sensor(name=lvdt_sensor(ch),
                        type=S.mjSENS_TENDONPOS if ch.is_tendon else S.mjSENS_JOINTPOS,
                        objtype=OBJ.mjOBJ_TENDON if ch.is_tendon else OBJ.mjOBJ_JOINT,
                        objname=ch.coordinate)
        spec.add_sensor(name=load_cell_sensor(ch), type=S.mjSENS_ACTUATORFRC,
                        objtype=OBJ.mjOBJ_ACTUATOR, objname=ch.actuator)
    return spec


def _raw_model(path) -> mujoco.MjModel:
    try:
        return mjcf.load_spec(path).compile()
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - MuJoCo's compiler error, named
        raise InputError(f"specimen file {str(path)!r} does not compile: {exc}") from None


def check_specimen(path, channels: Sequence, undriven: Sequence[str] = ()) -> None:
    """Raise InputError unless every channel's coordinate and oil-column actuator are in the file.

    Parameters
    ----------
    path : str or Path
        The MJCF file.
    channels : sequence of Channel
    undriven : sequence of str
        Joints no channel drives (``[specimen] undriven``).
    """
    model = _raw_model(path)
    src = f"specimen file {str(path)!r}"
    for ch in channels:
        what = "tendon" if ch.is_tendon else "joint"
        if ch.is_tendon:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, ch.coordinate)
            if i < 0:
                raise InputError(f"{src}: no tendon named {ch.coordinate!r} ({ch.table} tendon)")
            adr, num = int(model.tendon_adr[i]), int(model.tendon_num[i])
            if any(int(model.wrap_type[w]) != int(mujoco.mjtWrap.mjWRAP_JOINT)
                   for w in range(adr, adr + num)):
                raise InputError(f"{src}: tendon {ch.coordinate!r} ({ch.table} tendon) is not a "
                                 f"fixed tendon; expected <fixed> over slide or hinge joints")
        else:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ch.coordinate)
            if i < 0 or int(model.jnt_type[i]) not in _SLIDE_HINGE:
                raise InputError(f"{src}: no slide or hinge joint named {ch.coordinate!r} "
                                 f"({ch.table} joint)")
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, ch.actuator)
        if a < 0:
            raise InputError(f"{src}: no actuator named {ch.actuator!r} ({ch.table} actuator)")
        if (int(model.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_INTEGRATOR)
                or not model.actuator_gainprm[a, 0] > 0
                or model.actuator_biasprm[a, 1] != -model.actuator_gainprm[a, 0]):
            raise InputError(f"{src}: actuator {ch.actuator!r} is not an oil column; expected "
                             f"dyntype=\"integrator\" gainprm=\"k_h\" biastype=\"affine\" "
                             f"biasprm=\"0 -k_h\" with k_h > 0 (N/m)")
        trn = int(mujoco.mjtTrn.mjTRN_TENDON if ch.is_tendon else mujoco.mjtTrn.mjTRN_JOINT)
        if int(model.actuator_trntype[a]) != trn or model.actuator_trnid[a, 0] != i:
            raise InputError(f"{src}: actuator {ch.actuator!r} does not act on {what} "
                             f"{ch.coordinate!r} ({ch.table})")
        if model.actuator_gear[a, 0] != 1.0:
            raise InputError(f"{src}: actuator {ch.actuator!r} has gear {model.actuator_gear[a, 0]:g}; "
                             f"expected 1 (the piston moves with the {what})")
        for s in (lvdt_sensor(ch), load_cell_sensor(ch)):
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s) >= 0:
                raise InputError(f"{src}: sensor name {s!r} is vlab's for channel {ch.name}'s "
                                 f"transducers; rename that sensor")
    interface_transform(model, channels, src, undriven)


def interface_transform(model: mujoco.MjModel, channels: Sequence, src: str = "specimen file",
                        undriven: Sequence[str] = ()) -> tuple[list[str], np.ndarray]:
    """The specimen's joints and ``T`` (``x = T q``: interface coordinates from joint coordinates).

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled specimen.
    channels : sequence of Channel
    src : str
        The file, for messages.
    undriven : sequence of str
        Joints no channel drives (``[specimen] undriven``): left out of ``joints``
        and ``T``; each channel is then a joint (the path rule, :mod:`.path`).

    Returns
    -------
    joints : list of str
        The specimen's driven joints, in MuJoCo's order.
    T : ndarray, shape (n, n)
        Row ``i``: the coefficients of channel ``i``'s coordinate over ``joints``.
    """
    joints, driven = [], []
    names = [model.joint(j).name for j in range(model.njnt)]
    for name in undriven:
        if name not in names:
            raise InputError(f"{src}: no joint named {name!r} ([specimen] undriven); joints: "
                             f"{', '.join(names)}")
    if undriven and any(ch.is_tendon for ch in channels):
        raise InputError(f"{src}: [specimen] undriven needs every channel on a joint (a tendon "
                         f"channel with undriven joints is not supported)")
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in _SLIDE_HINGE:
            raise InputError(f"{src}: joint {model.joint(j).name or j!r} is not a slide or hinge "
                             f"joint; a displacement specimen has one-DOF joints only")
        if names[j] not in undriven:
            joints.append(names[j])
            driven.append(j)
    col = {int(model.jnt_dofadr[j]): k for k, j in enumerate(driven)}
    n = len(channels)
    T = np.zeros((n, len(joints)))
    for r, ch in enumerate(channels):
        if ch.is_tendon:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, ch.coordinate)
            adr, num = int(model.tendon_adr[i]), int(model.tendon_num[i])
            for w in range(adr, adr + num):
                T[r, col[int(model.jnt_dofadr[model.wrap_objid[w]])]] += float(model.wrap_prm[w])
        else:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ch.coordinate)
            if ch.coordinate in undriven:
                raise InputError(f"{src}: joint {ch.coordinate!r} is driven by {ch.table} and "
                                 f"listed in [specimen] undriven; allowed: one or the other")
            T[r, col[int(model.jnt_dofadr[j])]] = 1.0
    if len(joints) != n:
        raise InputError(f"{src}: the specimen has {len(joints)} joint(s) ({', '.join(joints)}) "
                         f"and {n} channel(s); every joint must be driven: one channel (joint or "
                         f"tendon) per joint, or the joint listed in [specimen] undriven")
    if abs(np.linalg.det(T)) < 1e-9:
        raise InputError(f"{src}: the channels' coordinates "
                         f"({', '.join(c.coordinate for c in channels)}) are not independent "
                         f"combinations of the joints ({', '.join(joints)})")
    return joints, T


@dataclass(frozen=True)
class SpecimenAtInterface:
    """The specimen linearised at rest, in the interface coordinates.

    Attributes
    ----------
    M, C, K : ndarray, shape (n, n)
        Mass (kg), damping (N·s/m), stiffness (N/m) for slide coordinates.
    joints : tuple of str
        The specimen's joints.
    T : ndarray
        ``x = T q``.
    linear : bool
        Whether the linear model is exact (slide joints, fixed tendons and no
        hinge or limit): otherwise the reference is a linearisation.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    joints: tuple
    T: np.ndarray
    linear: bool


def interface_model(spec: mujoco.MjSpec, channels: Sequence,
                    undriven: Sequence[str] = ()) -> SpecimenAtInterface:
    """The specimen's ``M, C, K`` at the channels' coordinates (linearised from its MJCF).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specimen as the lab loads it.
    channels : sequence of Channel
    undriven : sequence of str
        Joints no channel drives: held at rest in this model (``[specimen] undriven``).
    """
    model = spec.compile()
    joints, T = interface_transform(model, channels, undriven=undriven)
    identity = np.array_equal(T, np.eye(len(joints)))
    M, C, K = linearise(model, joints, None if identity else T)
    linear = (all(int(t) == int(mujoco.mjtJoint.mjJNT_SLIDE) for t in model.jnt_type)
              and not np.any(model.jnt_limited) and model.neq == 0)
    return SpecimenAtInterface(M, C, K, tuple(joints), T, bool(linear))


def integrator_name(spec: mujoco.MjSpec) -> str:
    """The specimen file's integrator as :class:`vlab.specimen.Specimen` names it.

    Parameters
    ----------
    spec : mujoco.MjSpec
    """
    names = {mujoco.mjtIntegrator.mjINT_EULER: "euler",
             mujoco.mjtIntegrator.mjINT_IMPLICITFAST: "implicitfast",
             mujoco.mjtIntegrator.mjINT_RK4: "rk4"}
    if spec.option.integrator not in names:
        raise InputError(f"specimen file: integrator {spec.option.integrator} is not supported; "
                         f"use euler, implicitfast or RK4")
    return names[spec.option.integrator]


class ChannelSpecimen(Specimen):
    """The specimen whose oil columns also answer to their channels' names.

    ``actuator_index("act1")`` gives the MJCF actuator of channel ``act1``
    (the fault injector and the interlocks name actuators by channel).

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt, dtp : float
        Control and physics steps, s.
    integrator : str
    aliases : dict
        ``{channel name: MJCF actuator name}``.
    """

    def __init__(self, spec: mujoco.MjSpec, dt: float, dtp: float, integrator: str, aliases: dict):
        super().__init__(spec, dt, dtp, integrator=integrator)
        self.aliases = dict(aliases)

    def actuator_index(self, name: str) -> int:
        """Index of actuator ``name`` (an MJCF actuator or a channel) in ``data.ctrl``."""
        return super().actuator_index(self.aliases.get(name, name))


class PrescribedSpecimen(Specimen):
    """The specimen with its interface coordinates following prescribed motions (ideal actuators).

    The commands of every step are kept (:meth:`push`); :meth:`advance` puts
    each interface coordinate where its command was ``delay`` steps ago (a
    pure delay; linear interpolation between samples for a fraction of a
    step; rest before the first), with velocity and acceleration from the
    command history: central differences when the delay is a step or more,
    one-sided second-order ones otherwise (``v = (3x₀ − 4x₁ + x₂)/2Δt``,
    ``a = (2x₀ − 5x₁ + 4x₂ − x₃)/Δt²``). The joints go to ``q = T⁻¹ x`` and
    MuJoCo's inverse dynamics (``qfrc_inverse``: inertia, springs and
    dampers) gives the forces the actuators must apply, back in the interface
    coordinates (``f = T⁻ᵀ f_q``).

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt : float
        Control step, s.
    joints : sequence of str
        The specimen's joints, in the order of ``T``'s columns.
    T : ndarray
        ``x = T q``.
    n_steps : int
        Steps of the run (the command history's length).
    delay_s : float
        The pure delay, s (0: ideal).
    """

    def __init__(self, spec: mujoco.MjSpec, dt: float, joints: Sequence[str], T: np.ndarray,
                 n_steps: int, delay_s: float = 0.0):
        super().__init__(spec, dt, dt, integrator="rk4")
        m = self.model
        ids = [mj_id(m, j) for j in joints]
        self.qadr = np.array([int(m.jnt_qposadr[j]) for j in ids], dtype=np.int64)
        self.dofs = np.array([int(m.jnt_dofadr[j]) for j in ids], dtype=np.int64)
        n = len(ids)
        identity = np.array_equal(T, np.eye(n))
        self._tinv = None if identity else np.linalg.inv(T)
        self.dt = dt
        self.delay_steps = float(delay_s) / dt
        #: row k + 1: the commands of step k (row 0: at rest), m
        self.history = np.zeros((n_steps + 2, n))
        self.last = 0
        #: the interface coordinates' displacement (m), velocity (m/s) of the last step
        self.x = np.zeros(n)
        self.v = np.zeros(n)
        self.force = np.zeros(n)
        self._a = np.zeros(n)
        self._q = np.zeros((3, n))
        self._qfrc = np.zeros(n)

    def push(self, command: np.ndarray) -> None:
        """The commands of the next step (m, one per interface coordinate)."""
        self.last += 1
        self.history[self.last] = command

    def _at(self, c: int, j: float) -> float:
        """Command of coordinate ``c`` at (fractional) sample ``j``; rest before 0."""
        if j <= 0.0:
            return 0.0
        last = self.last
        i = int(j)
        fr = j - i
        h = self.history
        if fr == 0.0 or i >= last:
            return float(h[min(i, last), c])
        return float(h[i, c] + fr * (h[i + 1, c] - h[i, c]))

    def advance(self) -> None:
        """Move the joints to the delayed commands and compute the forces they take."""
        dt, d = self.dt, self.data
        j = self.last - self.delay_steps
        centred = j + 1.0 <= self.last
        x, v, a = self.x, self.v, self._a
        for c in range(x.size):
            x[c] = x0 = self._at(c, j)
            if centred:
                xp, xm = self._at(c, j + 1.0), self._at(c, j - 1.0)
                v[c] = (xp - xm) / (2 * dt)
                a[c] = (xp - 2 * x0 + xm) / (dt * dt)
            else:
                x1, x2, x3 = self._at(c, j - 1.0), self._at(c, j - 2.0), self._at(c, j - 3.0)
                v[c] = (3 * x0 - 4 * x1 + x2) / (2 * dt)
                a[c] = (2 * x0 - 5 * x1 + 4 * x2 - x3) / (dt * dt)
        if self._tinv is None:
            q = (x, v, a)
        else:
            q = self._q
            for r, src in enumerate((x, v, a)):
                np.dot(self._tinv, src, out=q[r])
        for k in range(self.qadr.size):
            d.qpos[self.qadr[k]] = q[0][k]
            d.qvel[self.dofs[k]] = q[1][k]
            d.qacc[self.dofs[k]] = q[2][k]
        d.time += dt
        mujoco.mj_inverse(self.model, d)
        if self._tinv is None:
            for k in range(self.dofs.size):
                self.force[k] = d.qfrc_inverse[self.dofs[k]]
        else:
            np.take(d.qfrc_inverse, self.dofs, out=self._qfrc)
            np.dot(self._tinv.T, self._qfrc, out=self.force)


def mj_id(model: mujoco.MjModel, joint: str) -> int:
    """The index of joint ``joint``."""
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
