"""The reference of berkeley-insulator.

The conventional shake-table test (table + support + insulator), simulated and
linearised.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from vlab import mjcf
from vlab.errors import InputError
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, damped_modes
from vlab.loading.sensors import SensorArray
from vlab.params import ParamSet
from vlab.specimen import DivergenceError, Specimen

from .parameters import OUTPUTS, PARAMS, RIG_FILE, SPECIMEN_FILE, _NO_SENSORS, loop_steps
from .specimen import _cst_sensors, build_conventional
from .insulator import insulator_design
from .kernels import conventional_steps, disableflags_view


def rk4_physics_step(p: ParamSet) -> float:
    """Physics step of the RK4 models (ideal table, conventional test), s.

    ``loop.dt_physics_s`` when set; otherwise the control step divided by the
    smallest whole number that keeps MuJoCo's RK4 stable, with margin, for
    every mode of the linearised conventional test (support + insulator):
    ``|R(λh)| ≤ 1`` and ``|λh| ≤ 2.5`` with ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24``.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    float
    """
    dt, _ = loop_steps(p)
    if p["loop.dt_physics_s"]:
        return p["loop.dt_physics_s"]
    s = linearised_conventional(p).structure
    n = s.n_dof
    Minv = np.linalg.inv(s.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ s.K, -Minv @ s.C]])
    lam = np.linalg.eigvals(A)
    for k in range(1, 1000):
        z = lam * dt / k
        r = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
        if np.all(np.abs(r) <= 1.0) and np.all(np.abs(z) <= 2.5):
            return dt / k
    return dt / 1000


def _loop_acc(p: ParamSet, motion) -> np.ndarray:
    from vlab.motion import Motion
    dt, _ = loop_steps(p)
    if isinstance(motion, Motion):
        return np.asarray(motion.resampled(dt).acc, float)
    acc = np.asarray(motion, float)
    if acc.ndim != 1 or acc.size < 2 or not np.all(np.isfinite(acc)):
        raise InputError(f"ground acceleration: expected a finite 1-D array at the loop step "
                         f"(m/s²), found shape {acc.shape}")
    return acc


def conventional_test(p: ParamSet, motion, seed=None, noise: bool = False) -> dict:
    """The virtual conventional shake-table test (CST) of insulator and physical support.

    The insulator of the RTHS on a MuJoCo support (slide joint with the
    support's mass, stiffness and damping; :func:`build_conventional`), on an
    ideal table that reproduces ``motion`` exactly (apparent gravity in the
    table's frame, MuJoCo RK4 at the physics step, the ground acceleration
    held at its mean over each loop step).

    Parameters
    ----------
    p : ParamSet
    motion : Motion or ndarray
        The ground motion; an array is the acceleration at the loop step,
        m/s², from t = 0.
    seed : int, optional
        Seed of the sensor noise (with ``noise``).
    noise : bool, optional
        Read the sensors through the DAQ (noise, quantisation).

    Returns
    -------
    dict of ndarray
        ``time`` and the named outputs (:data:`OUTPUTS`) at every loop step
        from t = 0, plus ``insulator.strain_b`` (the +x gauge) and
        ``ground_acc``.
    """
    dt, _ = loop_steps(p)
    acc = _loop_acc(p, motion)
    n = acc.size - 1
    sp = Specimen(build_conventional(p), dt, rk4_physics_step(p), integrator="rk4")
    arr = SensorArray(_cst_sensors(p), sp, n, np.random.default_rng(seed), ideal=not noise)
    out = np.zeros((n + 1, len(arr.sensors)))
    gravity = sp.model.opt.gravity
    gravity[0] = -acc[0]
    sp.sense()
    out[0] = arr.read(0)
    done = conventional_steps(sp.kernel, arr.kernel, acc, gravity, disableflags_view(sp.model),
                              _NO_SENSORS, out)
    if done < n:
        raise DivergenceError(sp.divergence_message())
    return {"time": dt * np.arange(n + 1), "ground_acc": acc, "support.disp": out[:, 0],
            "support.abs_acc": out[:, 1], "insulator.top_abs_acc": out[:, 3],
            "insulator.base_strain": out[:, 4], "insulator.base_force": -out[:, 2],
            "insulator.strain_b": out[:, 5]}


@dataclass(frozen=True)
class LinearModel:
    """The linearised conventional test: structure and output maps.

    ``y = Dq·q + Dv·q̇ + Da·q̈ + Dg·ü_g`` for the outputs of :data:`OUTPUTS`
    (q: support slide, then the insulator hinges).

    Attributes
    ----------
    structure : LinearStructure
        M, C, K of support + insulator, ``ι`` = the support's slide.
    Dq, Dv, Da : ndarray, shape (n_out, n_dof)
    Dg : ndarray, shape (n_out,)
    """

    structure: LinearStructure
    Dq: np.ndarray
    Dv: np.ndarray
    Da: np.ndarray
    Dg: np.ndarray


def _linearise(p: ParamSet) -> LinearModel:
    model = build_conventional(p).compile()
    data = mujoco.MjData(model)
    n = model.nv
    mujoco.mj_forward(model, data)
    M = np.zeros((n, n))
    mujoco.mj_fullM(model, data, M)

    def force(q, v):
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(model, data)
        return data.qfrc_passive - data.qfrc_bias

    K, C = np.zeros((n, n)), np.zeros((n, n))
    z = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-7
        K[:, j] = -(force(e, z) - force(-e, z)) / 2e-7
        e[j] = 1e-5
        C[:, j] = -(force(z, e) - force(z, -e)) / 2e-5
    K, C = 0.5 * (K + K.T), 0.5 * (C + C.T)
    C[np.abs(C) < 1e-9 * np.max(np.abs(C))] = 0.0
    iota = np.zeros(n)
    iota[0] = 1.0
    structure = LinearStructure(M, C, K, iota=iota,
                                dof_names=["support"] + [f"hinge{i}" for i in range(1, n)])
    k_eps = insulator_design(p).strain_per_moment
    adr = {s: int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s)])
           for s in ("support_lvdt", "support_acc", "top_acc", "base_moment", "load_cell")}

    def y(q, v, a, ag):
        data.qpos[:], data.qvel[:], data.qacc[:] = q, v, a
        model.opt.gravity[0] = -ag
        mujoco.mj_inverse(model, data)
        sd = data.sensordata
        return np.array([sd[adr["support_lvdt"]], sd[adr["support_acc"]], sd[adr["top_acc"]],
                         -k_eps * sd[adr["base_moment"] + 1], -sd[adr["load_cell"]]])

    Dq, Dv, Da = (np.zeros((len(OUTPUTS), n)) for _ in range(3))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-7
        Dq[:, j] = (y(e, z, z, 0) - y(-e, z, z, 0)) / 2e-7
        e[j] = 1e-5
        Dv[:, j] = (y(z, e, z, 0) - y(z, -e, z, 0)) / 2e-5
        e[j] = 1.0
        Da[:, j] = (y(z, z, e, 0) - y(z, z, -e, 0)) / 2.0
    Dg = (y(z, z, z, 1.0) - y(z, z, z, -1.0)) / 2.0
    model.opt.gravity[0] = 0.0
    return LinearModel(structure, Dq, Dv, Da, Dg)


@functools.lru_cache(maxsize=16)
def _linear_cached(items: tuple, files: tuple) -> LinearModel:
    # ``files``: the specimen and rig files' digests (an edited file is a new model)
    return _linearise(ParamSet(PARAMS, dict(items)))


def linearised_conventional(p: ParamSet) -> LinearModel:
    """The linearised MuJoCo conventional test (cached per parameters).

    ``M`` from MuJoCo's mass matrix, ``K`` and ``C`` by central differences
    of the passive and bias forces at rest (the weight's P-Δ stiffness
    included), the output maps by central differences of the sensors under
    inverse dynamics.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    LinearModel
    """
    files = (mjcf.file_digest(mjcf.specimen_file(p, SPECIMEN_FILE)),
             mjcf.file_digest(mjcf.specimen_file(p, RIG_FILE, "specimen.rig_file")))
    return _linear_cached(tuple(sorted(p.values.items())), files)


def linear_reference(p: ParamSet, motion) -> dict:
    """Exact response of the linearised whole model (support + insulator).

    Parameters
    ----------
    p : ParamSet
    motion : Motion or ndarray
        The ground motion (an array: acceleration at the loop step, m/s²).

    Returns
    -------
    dict of ndarray
        ``time`` and the named outputs at every loop step from t = 0.
    """
    dt, _ = loop_steps(p)
    acc = _loop_acc(p, motion)
    lin = linearised_conventional(p)
    x, v, a_abs = simulate_linear(lin.structure, acc, dt)
    qdd = a_abs - np.outer(acc, lin.structure.iota)
    y = x @ lin.Dq.T + v @ lin.Dv.T + qdd @ lin.Da.T + np.outer(acc, lin.Dg)
    out = {"time": dt * np.arange(acc.size)}
    for i, name in enumerate(OUTPUTS):
        out[name] = y[:, i]
    return out


def coupled_frequencies(p: ParamSet) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and damping ratios of the whole (support + insulator) linear model.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    (freq_hz, zeta) : tuple of ndarray
    """
    s = linearised_conventional(p).structure
    return damped_modes(s.M, s.C, s.K)
