"""The insulator post's tuning.

Its design from the target frequencies and the seed's flange, built with MjSpec.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlab.errors import InputError
from vlab.hybrid.structure import damped_modes
from vlab.params import ParamSet

from .parameters import FLANGE_THICKNESS


@dataclass(frozen=True)
class InsulatorDesign:
    """The insulator's chain model, derived from the parameters.

    Attributes
    ----------
    height : float
        Post height, m.
    n_segments : int
        Rigid porcelain segments.
    segment_length, segment_mass : float
        m, kg.
    top_mass, flange_mass : float
        kg.
    core_radius : float
        Radius of the porcelain core at the gauges, m (``c`` of ``M·c/(EI)``).
    ei : float
        Flexural rigidity of the core, N·m².
    hinge_stiffness : float
        ``EI/ℓ`` of the joints between segments, N·m/rad.
    hinge_damping : float
        Dashpot of those joints, N·m·s/rad.
    flange_stiffness, flange_damping : float
        The base flange's rotational spring (N·m/rad, ``inf``: rigid) and
        dashpot (N·m·s/rad).
    base_stiffness : float
        The base hinge: the flange in series with the porcelain's lowest half
        segment, ``1/(1/k_f + ℓ/(2EI))``, N·m/rad.
    frequency_hz, damping_ratio : float
        First fixed-base mode of the linearised MuJoCo model.
    rod_frequency_hz : float
        First frequency of the porcelain chain on a rigid flange, Hz.
    omega_max : float
        Largest undamped circular frequency of the chain, rad/s.
    """

    height: float
    n_segments: int
    segment_length: float
    segment_mass: float
    top_mass: float
    flange_mass: float
    core_radius: float
    ei: float
    hinge_stiffness: float
    hinge_damping: float
    flange_stiffness: float
    flange_damping: float
    base_stiffness: float = 0.0
    frequency_hz: float = 0.0
    damping_ratio: float = 0.0
    rod_frequency_hz: float = 0.0
    omega_max: float = 0.0

    @property
    def total_mass(self) -> float:
        """Mass above the load cell, kg."""
        return self.segment_mass * self.n_segments + self.top_mass + self.flange_mass

    @property
    def strain_per_moment(self) -> float:
        """``c/(EI)``: strain per N·m of base bending moment."""
        return self.core_radius / self.ei


def _add_insulator(spec: mujoco.MjSpec, parent, z0: float, d: InsulatorDesign) -> None:
    """Add flange, porcelain chain, top fitting and the insulator's sensors under ``parent``."""
    cyl, S, OBJ = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtSensor, mujoco.mjtObj
    porcelain = [0.55, 0.33, 0.22, 1]
    base = parent.add_body(name="insulator_base", pos=[0, 0, z0])
    base.add_geom(name="flange", type=cyl, size=[0.16, FLANGE_THICKNESS / 2, 0],
                  pos=[0, 0, FLANGE_THICKNESS / 2], mass=d.flange_mass, rgba=[0.5, 0.5, 0.52, 1],
                  contype=0, conaffinity=0)
    base.add_site(name="load_cell")
    body, z = base, FLANGE_THICKNESS
    r_geom = 1.4 * d.core_radius     # sheds: the mass sits a little outside the core
    ell = d.segment_length
    for i in range(d.n_segments):
        body = body.add_body(name=f"insulator_seg{i + 1}", pos=[0, 0, z])
        flange = i == 0
        body.add_joint(name=f"insulator_h{i + 1}", type=mujoco.mjtJoint.mjJNT_HINGE,
                       axis=[0, 1, 0],
                       stiffness=d.base_stiffness if flange else d.hinge_stiffness,
                       damping=d.flange_damping if flange else d.hinge_damping)
        body.add_geom(type=cyl, fromto=[0, 0, 0, 0, 0, ell], size=[r_geom, 0, 0],
                      mass=d.segment_mass, rgba=porcelain, contype=0, conaffinity=0)
        for j in range(1, 4):   # sheds, drawn only
            body.add_geom(type=cyl, size=[r_geom * 1.45, 0.008, 0], pos=[0, 0, ell * j / 4],
                          mass=0.0, rgba=porcelain, contype=0, conaffinity=0, group=1)
        if flange:
            body.add_site(name="base_gauge")
        z = ell
    if d.top_mass > 0:
        body.add_geom(name="jaw", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.12, 0.06, 0.05],
                      pos=[0, 0, ell + 0.05], mass=d.top_mass, rgba=[0.75, 0.75, 0.78, 1],
                      contype=0, conaffinity=0)
    body.add_site(name="insulator_top", pos=[0, 0, ell])
    spec.add_sensor(name="load_cell", type=S.mjSENS_FORCE, objtype=OBJ.mjOBJ_SITE,
                    objname="load_cell")
    spec.add_sensor(name="base_moment", type=S.mjSENS_TORQUE, objtype=OBJ.mjOBJ_SITE,
                    objname="base_gauge")
    spec.add_sensor(name="top_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="insulator_top")


def _base_spec(name: str) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                            rgba=[0.85, 0.85, 0.85, 1], contype=0, conaffinity=0)
    return spec


def _fixed_base_spec(d: InsulatorDesign, gravity: bool = True) -> mujoco.MjSpec:
    """The insulator alone on a rigid base (the table frame)."""
    spec = _base_spec("berkeley-insulator-fixed-base")
    if not gravity:
        spec.option.gravity = [0, 0, 0]
    _add_insulator(spec, spec.worldbody, 0.0, d)
    return spec


def _chain_matrices(d: InsulatorDesign, gravity: bool = True):
    """Mass matrix and gravity stiffness of the fixed-base chain (hinge springs excluded)."""
    model = _fixed_base_spec(d, gravity).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    n = model.nv
    M = np.zeros((n, n))
    mujoco.mj_fullM(model, data, M)
    Kg = np.zeros((n, n))
    eps = 1e-6
    for j in range(n):
        for sgn in (1.0, -1.0):
            data.qpos[:] = 0.0
            data.qpos[j] = sgn * eps
            mujoco.mj_forward(model, data)
            Kg[:, j] += sgn * data.qfrc_bias / (2 * eps)
    data.qpos[:] = 0.0
    return M, 0.5 * (Kg + Kg.T)


def _freqs(M, K) -> np.ndarray:
    import scipy.linalg
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0))


def design_insulator(height: float, mass: float, top_mass: float, flange_mass: float,
                     segments: int, core_diameter: float, youngs_modulus: float,
                     frequency_hz: float | None, damping_ratio: float,
                     flange_stiffness: float | None = None, gravity: bool = True) -> InsulatorDesign:
    """Build the insulator's chain model and tune its base flange.

    Parameters
    ----------
    height, mass, top_mass, flange_mass : float
        m, kg, kg, kg.
    segments : int
        Rigid segments of the porcelain.
    core_diameter : float
        Porcelain core diameter, m (solid circular section).
    youngs_modulus : float
        Pa.
    frequency_hz : float or None
        Wanted first fixed-base frequency, Hz; the flange's rotational
        stiffness is solved for it. None: use ``flange_stiffness``.
    damping_ratio : float
        First-mode damping ratio (flange dashpot) and the ratio of the rod's
        own bending mode (hinge dashpots, stiffness-proportional, capped at
        half-critical damping of the highest mode of the chain).
    flange_stiffness : float or None, optional
        Base rotational stiffness, N·m/rad, when ``frequency_hz`` is None
        (``math.inf``: a rigid base, the porcelain alone).
    gravity : bool, optional
        Include the weight's (P-Δ) stiffness.

    Returns
    -------
    InsulatorDesign

    Raises
    ------
    InputError
        When the porcelain alone is not stiffer than the wanted frequency.
    """
    n = int(segments)
    if n < 2:
        raise InputError(f"insulator.segments={segments!r}: expected at least 2")
    ell = height / n
    r = core_diameter / 2
    ei = youngs_modulus * math.pi * core_diameter ** 4 / 64
    k_h = ei / ell
    proto = InsulatorDesign(height, n, ell, mass / n, top_mass, flange_mass, r, ei, k_h, 0.0,
                            math.inf, 0.0)
    M, Kg = _chain_matrices(proto, gravity)

    def k_base(kf):   # the flange in series with the porcelain's lowest half segment
        return 2 * k_h if math.isinf(kf) else 1.0 / (1.0 / kf + 0.5 / k_h)

    def K_of(kf):
        return Kg + np.diag([k_base(kf)] + [k_h] * (n - 1))

    w_rod = _freqs(M, K_of(math.inf))
    f_rod = w_rod[0] / (2 * math.pi)
    if frequency_hz is not None:
        if not frequency_hz < 0.999 * f_rod:
            raise InputError(f"insulator.frequency_hz={frequency_hz:g} Hz: the porcelain chain "
                             f"alone (rigid flange) is {f_rod:.3g} Hz; ask for less or stiffen it "
                             "(insulator.core_diameter, insulator.youngs_modulus)")
        from scipy.optimize import brentq

        def gap(logk):
            return _freqs(M, K_of(math.exp(logk)))[0] / (2 * math.pi) - frequency_hz
        lo, hi = math.log(k_h) - 2.0, math.log(k_h) + 2.0
        while gap(lo) > 0:
            lo -= 2.0
        while gap(hi) < 0:
            hi += 2.0
        kf = math.exp(brentq(gap, lo, hi, xtol=1e-13, rtol=1e-13))
    else:
        kf = math.inf if flange_stiffness is None else float(flange_stiffness)
    K = K_of(kf)
    w = _freqs(M, K)
    # rod hinges: stiffness-proportional, ζ at the rod's own first bending frequency, capped
    # so that the highest mode is at most half-critically damped (an overdamped chain mode
    # is a fast real pole that an explicit integrator must resolve)
    beta = min(2 * damping_ratio / w_rod[0], 1.0 / w[-1])
    c_h = float(beta * k_h)

    def zeta_of(cf):
        _f, z = damped_modes(M, np.diag([cf] + [c_h] * (n - 1)), K)
        return float(z[0])
    cf = 0.0
    if damping_ratio > 0 and zeta_of(0.0) < damping_ratio:
        from scipy.optimize import brentq
        hi = 2 * damping_ratio * k_base(kf) / w[0]
        while zeta_of(hi) < damping_ratio:
            hi *= 2
        cf = brentq(lambda c: zeta_of(c) - damping_ratio, 0.0, hi, xtol=1e-10 * hi)
    _f, z = damped_modes(M, np.diag([cf] + [c_h] * (n - 1)), K)
    return InsulatorDesign(height, n, ell, mass / n, top_mass, flange_mass, r, ei, k_h, c_h, kf,
                           cf, base_stiffness=k_base(kf), frequency_hz=float(w[0] / (2 * math.pi)),
                           damping_ratio=float(z[0]), rod_frequency_hz=float(f_rod),
                           omega_max=float(w[-1]))


_INSULATOR_KEYS = ("insulator.height", "insulator.mass", "insulator.top_mass",
                   "insulator.flange_mass", "insulator.segments", "insulator.core_diameter",
                   "insulator.youngs_modulus", "insulator.frequency_hz",
                   "insulator.damping_ratio")


@functools.lru_cache(maxsize=32)
def _design_cached(values: tuple) -> InsulatorDesign:
    return design_insulator(*values)


def insulator_design(p: ParamSet) -> InsulatorDesign:
    """The insulator model of the preset parameters (cached, :func:`design_insulator`).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    InsulatorDesign
    """
    return _design_cached(tuple(p[k] for k in _INSULATOR_KEYS))
