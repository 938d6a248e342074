"""Commissioning the Lehigh labs.

The frame's flexibility and bracing tests, the servo identification and the damper
regulator's design.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from vlab.devices.damper_control import design_lqg_regulator
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab import mjcf
from vlab.params import ParamSet

from .parameters import ACTUATORS, KN, K_FRAME
from .specimen import _advance_with_extra, _make_specimen

if TYPE_CHECKING:
    from .lab import LehighLab

_HARDWARE_PREFIXES = ("dbf.", "actuator.", "hydraulics.", "servo.", "sensors.", "identification.",
                      "loop.", "damper.driver", "damper.coil")
#: parameters under those prefixes that change no commissioning: the rehearsal's stand-in for
#: the actuators (the commissioning identifies the rig as built)
_NOT_HARDWARE = ("actuator.model", "actuator.delay_ms")


def _servo_loops(lab: LehighLab, p: ParamSet, dt: float):
    """The three actuators' specs, valves and inner servo-loops (P + differential pressure)."""
    specs = lab.actuator_specs(p)
    settings = TableServoSettings(kp=p["servo.kp"], dp_gain=p["servo.dp_gain"],
                                  dp_highpass_hz=p["servo.dp_highpass_hz"])
    return (specs, [ServoValve(s, dt) for s in specs],
            [TableServo(settings, s, dt) for s in specs])



def identification_damper_command(p: ParamSet) -> float:
    """Damper command held during the servo identification, V.

    The servo-hydraulic model is identified on the specimen as it will be
    tested: a damper that is on stiffens the floor it acts on (its pre-yield
    stiffness in series with the bracing), and an LQG designed with the damper
    off can lose stability when it is on. ``auto`` identifies with the damper
    on except for the passive-off test.
    """
    state = p["identification.damper_state"]
    if state == "auto":
        state = "off" if p["damper.control"] == "passive-off" else "on"
    return p["damper.v_max"] if state == "on" else 0.0


def _hardware_items(lab: LehighLab, p: ParamSet) -> tuple:
    """The parameters the commissioning depends on, and the specimen file's content.

    The file's digest (last item, ``"#specimen.digest"``) keys the cached
    identifications and regulator designs: an edited specimen file is a new
    specimen. :func:`_params_of` turns the items back into parameters.
    """
    items = tuple(sorted((k, v) for k, v in p.values.items()
                         if (k.startswith(_HARDWARE_PREFIXES) or k == "specimen.file")
                         and k not in _NOT_HARDWARE))
    path = mjcf.specimen_file(p, f"{lab.case.id}.xml")
    return items + (("#specimen.digest", mjcf.file_digest(path)),)


def _params_of(lab: LehighLab, items: tuple, **more) -> ParamSet:
    values = {k: v for k, v in items if not k.startswith("#")}
    values.update(more)
    return ParamSet(lab.PARAMS, values)


def flexibility_test(lab: LehighLab, p: ParamSet, floor: int, amplitude_n: float = 300.0e3,
                     freq_hz: float = 0.1, cycles: float = 1.25, rate_hz: float = 128.0,
                     rng: np.random.Generator | None = None):
    """Quasi-static test: one floor loaded cyclically, the other floors free (zero force).

    The loaded floor's actuator works in force control (the force is applied
    exactly); the other actuators hold zero force (they are disconnected);
    the damper is off. LVDTs are sampled at ``rate_hz`` with their noise.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    floor : int
        Loaded floor, 1…3.
    amplitude_n : float
        Force amplitude, N.
    freq_hz : float
        Loading frequency, Hz (quasi-static: far below the frame's 4.6 Hz).
    cycles : float
        Cycles applied.
    rate_hz : float
        Sampling rate, Hz (the seed's 128 Hz).
    rng : numpy.random.Generator, optional
        Sensor noise.

    Returns
    -------
    force : ndarray, shape (n,)
        Applied force, N.
    disp : ndarray, shape (n, 3)
        Measured floor displacements, m.
    """
    rng = np.random.default_rng(7) if rng is None else rng
    dt = 1.0 / rate_hz
    sp = _make_specimen(lab, p, ideal=True, dt=dt, dtp=dt / 8, kinematic=False)
    n = int(round(cycles / freq_hz / dt))
    t = np.arange(1, n + 1) * dt
    force = amplitude_n * np.sin(2 * np.pi * freq_hz * t)
    dof = sp.floor_dofs[floor - 1]
    sig = p["sensors.lvdt_noise"]
    disp = np.zeros((n, 3))
    for k in range(n):
        f0 = force[k - 1] if k else 0.0
        _advance_with_extra(sp, dof, 0.5 * (f0 + force[k]))   # the mean force over the step
        for i, dd in enumerate(sp.floor_dofs):
            disp[k, i] = sp.data.qpos[dd] + sig * rng.standard_normal()
    return force, disp


def _branch_slopes(force: np.ndarray, disp: np.ndarray) -> np.ndarray:
    """Average of the least-squares slopes of the loading and unloading branches (seed Fig. 4)."""
    df = np.diff(force, prepend=force[0])
    slopes = []
    for sel in (df > 0, df < 0):
        f = force[sel]
        a = np.column_stack([f, np.ones_like(f)])
        coef, *_ = np.linalg.lstsq(a, disp[sel], rcond=None)
        slopes.append(coef[0])
    return 0.5 * (slopes[0] + slopes[1])


def identify_frame_stiffness(lab: LehighLab, p: ParamSet) -> dict:
    """The seed's flexibility-test identification of the DBF stiffness matrix.

    Three quasi-static tests (one floor loaded at a time); each gives one
    column of the flexibility matrix (average slope of the loading and
    unloading branches); the flexibility matrix is inverted and the
    off-diagonal terms averaged.

    Returns
    -------
    dict
        ``flexibility`` (m/N), ``stiffness`` (N/m, symmetric), ``true``
        (the model's ``K_FRAME``), ``max_error_pct`` (largest entry error
        relative to the largest entry of the true matrix).
    """
    rng = np.random.default_rng(11)
    flex = np.zeros((3, 3))
    for j in range(1, 4):
        force, disp = flexibility_test(lab, p, j, rng=rng)
        flex[:, j - 1] = _branch_slopes(force, disp)
    k = np.linalg.inv(flex)
    k = 0.5 * (k + k.T)
    err = 100.0 * np.max(np.abs(k - K_FRAME)) / np.max(np.abs(K_FRAME))
    return {"flexibility": flex, "stiffness": k, "true": K_FRAME.copy(), "max_error_pct": float(err)}


def bracing_stiffness_test(lab: LehighLab, p: ParamSet, duration_s: float = 6.0,
                           amplitude_m: float = 0.004, freq_hz: float = 1.5, command_v: float = 2.5,
                           seed: int = 5):
    """Dynamic actuator test for the bracing stiffness (the seed's eq. 5 and Fig. 5b).

    The three actuators drive the floors sinusoidally (inner servo-loops only)
    with the dampers on; per sample ``k_br = F_MR / ((x_i − x_{i−1}) − x_piston)``
    from the damper load cell, the actuator LVDTs and the damper LVDT; the
    value of highest occurrence in a logarithmic histogram is the estimate.

    Returns
    -------
    dict
        ``{"samples": [array per damper], "estimate": ndarray (N/m),
        "true": ndarray (N/m), "error_pct": ndarray}``
    """
    dt, _ = lab.loop_steps(p)
    n = int(round(duration_s / dt))
    rng = np.random.default_rng(seed)
    sp = _make_specimen(lab, p, ideal=False)
    arr = SensorArray(lab.sensors(p, False), sp, n, rng)
    _, valves, servos = _servo_loops(lab, p, dt)
    ia = [sp.actuator_index(a) for a in ACTUATORS]
    il = [arr.index(f"act{i}.lvdt") for i in range(1, 4)]
    ilc = [arr.index(f"act{i}.load_cell") for i in range(1, 4)]
    idl = [arr.index(f"damper{j}.lvdt") for j in range(1, lab.n_dampers + 1)]
    shape = np.array([0.4, 0.8, 1.0])
    for dmp in sp.dampers:
        dmp.set_command(command_v)
    x = np.zeros(3)
    fm = np.zeros(3)
    sig_f = p["sensors.damper_force_noise"]
    samples = [[] for _ in sp.dampers]
    t_ramp = 1.0
    for k in range(n):
        t = (k + 1) * dt
        env = min(1.0, t / t_ramp)
        ref = amplitude_m * env * math.sin(2 * math.pi * freq_hz * t) * shape
        for i in range(3):
            v = servos[i].step(ref[i], 0.0, x[i], fm[i])
            sp.ctrl[ia[i]] = valves[i].flow_rate(v, sp.actuator_force[ia[i]])
        sp.advance()
        sp.sense()
        vals = arr.read(k + 1)
        x = np.array([vals[i] for i in il])
        fm = np.array([vals[i] for i in ilc])
        if t < t_ramp:
            continue
        for j, fl in enumerate(lab.case.damper_floors):
            f_mr = sp.damper_force[j] + sig_f * rng.standard_normal()
            below = x[fl - 2] if fl > 1 else 0.0
            deform = (x[fl - 1] - below) - vals[idl[j]]
            if deform != 0.0:
                samples[j].append(f_mr / deform)
    est = []
    for s in samples:
        s = np.asarray(s)
        s = s[s > 0]
        edges = np.logspace(5, 10, 251)
        cnt, _ = np.histogram(s, edges)
        i = int(np.argmax(cnt))
        est.append(math.sqrt(edges[i] * edges[i + 1]))
    est = np.array(est)
    true = lab.brace_stiffness(p)
    return {"samples": [np.asarray(s) for s in samples], "estimate": est, "true": true,
            "error_pct": 100.0 * (est - true) / true}


@functools.lru_cache(maxsize=8)
def _identification(lab: LehighLab, items: tuple) -> dict:
    p = _params_of(lab, items)
    frame = identify_frame_stiffness(lab, p)
    brace = bracing_stiffness_test(lab, p)
    summary = {
        "frame_stiffness_kN_m": np.round(frame["stiffness"] / KN, 1).tolist(),
        "frame_stiffness_true_kN_m": np.round(frame["true"] / KN, 1).tolist(),
        "frame_stiffness_max_error_pct": round(frame["max_error_pct"], 2),
        "bracing_stiffness_kN_m": np.round(brace["estimate"] / KN, 0).tolist(),
        "bracing_stiffness_true_kN_m": np.round(brace["true"] / KN, 0).tolist(),
        "bracing_stiffness_error_pct": np.round(brace["error_pct"], 2).tolist(),
    }
    return {"frame": frame, "brace": brace, "summary": summary}


def servo_identification_run(lab: LehighLab, p: ParamSet, command_v: float | None = None,
                             seed: int = 12345, commands: np.ndarray | None = None):
    """Drive the three closed servo-loops with independent band-limited noise; return u, d, dt.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    command_v : float, optional
        Damper command held during the test, V (default
        :func:`identification_damper_command`).
    seed : int
        Excitation and noise seed.
    commands : ndarray, shape (n, 3), optional
        The displacement commands (m) instead of the noises (``n`` steps).

    Returns
    -------
    u : ndarray, shape (n, 3)
        Displacement commands, m.
    d : ndarray, shape (n, 3)
        Measured (LVDT) displacements at the end of each step, m.
    dt : float
    """
    from vlab.identification import band_limited_noise
    dt, _ = lab.loop_steps(p)
    n = int(round(p["identification.duration_s"] / dt)) if commands is None else len(commands)
    rng = np.random.default_rng(seed)
    sp = _make_specimen(lab, p, ideal=False)
    arr = SensorArray(lab.sensors(p, False), sp, n, rng)
    _, valves, servos = _servo_loops(lab, p, dt)
    ia = [sp.actuator_index(a) for a in ACTUATORS]
    il = [arr.index(f"act{i}.lvdt") for i in range(1, 4)]
    ilc = [arr.index(f"act{i}.load_cell") for i in range(1, 4)]
    for dmp in sp.dampers:
        dmp.set_command(identification_damper_command(p) if command_v is None else command_v)
    if commands is None:
        fhi = min(50.0, 0.4 / dt)
        u = np.column_stack([band_limited_noise(n, dt, fhi, rms=p["identification.rms_m"],
                                                f_lo=0.1, seed=seed + i) for i in range(3)])
        ramp = np.minimum(1.0, np.arange(n) * dt / 0.5)
        u *= ramp[:, None]
    else:
        u = np.asarray(commands, float)
    d = np.zeros((n, 3))
    x = np.zeros(3)
    fm = np.zeros(3)
    for k in range(n):
        for i in range(3):
            v = servos[i].step(u[k, i], 0.0, x[i], fm[i])
            sp.ctrl[ia[i]] = valves[i].flow_rate(v, sp.actuator_force[ia[i]])
        sp.advance()
        sp.sense()
        vals = arr.read(k + 1)
        for i in range(3):
            x[i] = vals[il[i]]
            fm[i] = vals[ilc[i]]
        d[k] = x
    return u, d, dt


@functools.lru_cache(maxsize=8)
def _servo_identification(lab: LehighLab, items: tuple, command_v: float):
    from vlab.identification import mimo_frf
    p = _params_of(lab, items)
    u, d, dt = servo_identification_run(lab, p, command_v)
    skip = int(round(1.0 / dt))
    nper = 1 << int(round(math.log2(2.0 / dt)))
    return mimo_frf(u[skip:], u[skip:], d[skip:], dt, nperseg=nper)


@functools.lru_cache(maxsize=32)
def _regulator(lab: LehighLab, items: tuple, law: str, q: float, design: str, ground_rms: float,
               sensor_noise: float, structure_model: str | None = None):
    # the regulator is designed on the whole structure: its analytical model is part of the key
    extra = {} if structure_model is None else {"structure.model": structure_model}
    p = _params_of(lab, items, **extra)
    dt, _ = lab.loop_steps(p)
    if design == "identified":
        ident = _identification(lab, items)
        whole = lab.whole(p, mass_factor=1.0, k_frame=ident["frame"]["stiffness"],
                          k_brace=ident["brace"]["estimate"])
    else:
        whole = lab.whole(p, mass_factor=1.0)
    return design_lqg_regulator(whole.design_model(), dt, q, ground_rms=ground_rms,
                                sensor_noise=sensor_noise)
