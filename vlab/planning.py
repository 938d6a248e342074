"""Planning a test before lab time: virtual identification and stability prediction.

What ``vlab identify`` and ``vlab stability`` do:

* :func:`identify_lab` — drive a preset's loading system with the specimen
  attached by band-limited white noise, estimate the frequency response
  (H1), fit a low-order transfer function and write ``frf.csv``,
  ``model.json`` and ``bode.png``;
* :func:`stability_lab` — the partition's critical delay, the delay the
  loading system is expected to have with the chosen compensator (measured
  on the virtual set-up), whether the test is stable and by what margin,
  and the spread under the preset's parameter uncertainty.

A lab module provides the two hooks ``identify(p, seed) -> dict`` and
``stability(p, compensator, seed, n_samples) -> dict``; for jhu-4story, whose
module is not extended, they live here (:func:`jhu_identify`,
:func:`jhu_stability`).

jhu-4story (force-based partition, seed 001). Storey 1 is physical,
``D_p(s) = m s² + c s + k`` relative to the (ideal) table; the computed
storeys ``D_c(s) = M_c s² + C_c s + K_c``, relative to floor 1, are driven by
floor 1's absolute acceleration and return the first computed storey's force
``f = (k + c s) y_1``. Eliminating ``y`` in free vibration,
``f = −Q(s) x_1`` with

    Q(s) = s² (k + c s) [D_c(s)⁻¹ M_c ι]_1,

and a delay τ of the force actuator gives the characteristic equation

    D_p(s) + e^{−sτ} G_f(s) Q(s) = 0

(``G_f`` the closed force loop, 1 for an ideal actuator). At τ = 0 and
``G_f = 1`` it is the whole 4-storey building's. This is the single-interface
form of :func:`vlab.stability.critical_delay_interface` with the storey as
the "numerical" part and ``Q`` (``G_f Q``) as a callable impedance; the
acceleration feedback has no delay (accelerometer), the table is taken as
ideal and the control–structure interaction the decoupling controller removes
is ignored.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from vlab.errors import InputError

__all__ = ["identify_lab", "stability_lab", "write_identification", "loop_delay_figures",
           "summarise_samples", "compensator_factory", "jhu_interface_impedance", "jhu_identify",
           "jhu_stability"]


# ---------------------------------------------------------------------------
# Shared helpers
# ---------------------------------------------------------------------------
def summarise_samples(values) -> dict:
    """Mean, standard deviation and 5/95 % percentiles of finite samples.

    Parameters
    ----------
    values : array_like
        The samples (any unit).

    Returns
    -------
    dict
        ``mean``, ``std`` (ddof 1), ``p5``, ``p95``, ``min``, ``max`` and ``n_finite``.
    """
    v = np.asarray(values, float)
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return {"mean": float("inf"), "std": float("nan"), "p5": float("inf"),
                "p95": float("inf"), "min": float("inf"), "max": float("inf"), "n_finite": 0}
    return {"mean": float(fin.mean()), "std": float(fin.std(ddof=1)) if fin.size > 1 else 0.0,
            "p5": float(np.percentile(fin, 5)), "p95": float(np.percentile(fin, 95)),
            "min": float(fin.min()), "max": float(fin.max()), "n_finite": int(fin.size)}


def loop_delay_figures(target: np.ndarray, measured: np.ndarray, dt: float, f_hz: float,
                       skip_s: float = 0.0) -> dict:
    """Delay of a (compensated) loop from a target and its measurement.

    Parameters
    ----------
    target, measured : ndarray
        Equal-length histories, one sample per loop step.
    dt : float
        Loop step, s.
    f_hz : float
        Frequency at which the phase delay is read, Hz.
    skip_s : float
        Initial part left out (adaptation), s.

    Returns
    -------
    dict
        ``phase_delay_at_critical_s`` (−phase/ω of the H1 estimate at
        ``f_hz``), ``gain_at_critical`` (its magnitude), ``mean_phase_delay_s``
        (coherence-weighted mean phase delay over 0.5–5 Hz) and
        ``xcorr_delay_s`` (lag maximising the cross-correlation).
    """
    from vlab.identification import h1_frf, phase_delay
    from vlab.metrics import delay_by_xcorr
    k0 = int(round(skip_s / dt))
    u, y = np.asarray(target, float)[k0:], np.asarray(measured, float)[k0:]
    nper = int(2 ** round(math.log2(2.0 / dt)))
    nper = min(nper, 1 << int(math.floor(math.log2(len(u) / 4))))
    frf = h1_frf(u, y, dt, nperseg=nper, fmax=min(50.0, 0.45 / dt))
    band = frf.band(0.5, 5.0)
    mean = float(np.average([phase_delay(frf, f) for f in band.freq_hz], weights=band.coherence))
    gain = float(np.interp(f_hz, frf.freq_hz, np.abs(frf.H)))
    return {"phase_delay_at_critical_s": phase_delay(frf, f_hz), "gain_at_critical": gain,
            "mean_phase_delay_s": mean, "xcorr_delay_s": delay_by_xcorr(u, y, dt)}


def delay_verdict(tau_cr_s: float, f_cr_hz: float, figures: Mapping[str, float],
                  loop: str = "loop") -> dict:
    """The stability keys every ``stability`` hook reports, from the critical delay and the
    delay figures of the compensated loop (:func:`loop_delay_figures`).

    Parameters
    ----------
    tau_cr_s : float
        Critical pure delay of the partition, s.
    f_cr_hz : float
        Its crossing frequency, Hz.
    figures : mapping
        :func:`loop_delay_figures` of the compensated loop; the expected delay is its
        phase delay at the critical frequency.
    loop : str
        What the loop is called in ``expected_delay_definition``.
    """
    expected = figures["phase_delay_at_critical_s"]
    return {
        "critical_delay_ms": 1e3 * tau_cr_s,
        "critical_frequency_hz": f_cr_hz,
        "expected_delay_ms": 1e3 * expected,
        "expected_delay_definition": f"phase delay of the compensated {loop} at the critical "
                                     "frequency, measured on the virtual set-up",
        "expected_delay_xcorr_ms": 1e3 * figures["xcorr_delay_s"],
        "expected_mean_phase_delay_ms": 1e3 * figures["mean_phase_delay_s"],
        "loop_gain_at_critical": figures["gain_at_critical"],
        "stable": bool(expected < tau_cr_s),
        "margin_ms": 1e3 * (tau_cr_s - expected),
        "delay_ratio": expected / tau_cr_s if tau_cr_s > 0 else float("inf"),
    }


def compensator_factory(preset, spec: Any = None):
    """A callable making the compensator ``spec`` of a preset's primary channel.

    Parameters
    ----------
    preset : vlab.labs.Preset
    spec : str, Compensator, control model or None
        As ``--compensator`` (None: the preset's default).

    Returns
    -------
    callable
        ``() -> Compensator``: a new instance per call for a name, the
        (wrapped) object itself otherwise.
    """
    from vlab.controllers.user import as_compensator
    obj = preset.default_compensator if spec is None else spec
    channel = preset.primary_channel
    as_compensator(obj, channel, preset.compensators, preset.mimo_channels)     # validate now
    return lambda: as_compensator(obj, channel, preset.compensators, preset.mimo_channels)


def _tf_lists(tf) -> tuple[list, list]:
    num = [float(v) for v in np.atleast_1d(np.asarray(tf.num[0][0], float))]
    den = [float(v) for v in np.atleast_1d(np.asarray(tf.den[0][0], float))]
    return num, den


def write_identification(lab_id: str, result: Mapping[str, Any], out_dir) -> dict:
    """Write ``frf.csv``, ``model.json`` and ``bode.png`` of an identification.

    Parameters
    ----------
    lab_id : str
        Preset id (for the file contents).
    result : mapping
        What a lab's ``identify`` hook returns (``frf``, ``model``,
        ``delay_s``, ``equivalent_delay_s``, ``fit_error_pct``, ``fit_band_hz``,
        ``channel``, ``input``, ``output`` …).
    out_dir : str or Path
        Directory (created if missing).

    Returns
    -------
    dict
        ``{"frf": path, "model": path, "bode": path}`` (str).
    """
    from vlab.identification import bode_plot
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frf, model = result["frf"], result["model"]
    p_csv = frf.to_csv(out / "frf.csv")
    num, den = _tf_lists(model)
    poles = np.roots(den) if len(den) > 1 else np.array([])
    doc = {
        "lab": lab_id,
        "channel": result.get("channel"),
        "input": result.get("input"),
        "output": result.get("output"),
        "model": "continuous transfer function N(s)/D(s), coefficients in descending powers "
                 "of s (SI units, s in rad/s)",
        "numerator": num,
        "denominator": den,
        "poles_hz": [{"frequency_hz": float(abs(z) / (2 * np.pi)),
                      "damping_ratio": float(-z.real / abs(z)) if abs(z) > 0 else 1.0}
                     for z in poles if z.imag >= 0],
        "static_gain": float(num[-1] / den[-1]) if den[-1] != 0 else None,
        "equivalent_delay_ms": 1e3 * float(result["equivalent_delay_s"]),
        "equivalent_delay_band_hz": result.get("equivalent_delay_band_hz", [0.5, 10.0]),
        "mean_phase_delay_ms": 1e3 * float(result["delay_s"]),
        "mean_phase_delay_band_hz": result.get("delay_band_hz", [0.5, 5.0]),
        "fit_band_hz": list(result.get("fit_band_hz", [])),
        "fit_error_pct": float(result["fit_error_pct"]),
    }
    for key in ("closed_form_error_pct", "plant", "excitation"):
        if key in result:
            doc[key] = result[key]
    p_json = out / "model.json"
    p_json.write_text(json.dumps(doc, indent=2))
    band = result.get("fit_band_hz") or [None, None]
    p_png = bode_plot(frf, model, out / "bode.png",
                      title=f"{lab_id}: {result.get('channel')} (H1 and fitted model)",
                      labels=["fitted model"], fmin=band[0], fmax=band[1])
    return {"frf": str(p_csv), "model": str(p_json), "bode": str(p_png)}


def _hooks(lab_id: str):
    from vlab.labs import get_preset
    preset = get_preset(lab_id)
    mod = preset.module
    ident = getattr(mod, "identify", None) or _LOCAL_HOOKS.get(lab_id, (None, None))[0]
    stab = getattr(mod, "stability", None) or _LOCAL_HOOKS.get(lab_id, (None, None))[1]
    return preset, ident, stab


# ---------------------------------------------------------------------------
# Public drivers
# ---------------------------------------------------------------------------
def identify_lab(lab_id: str, out_dir, overrides: Optional[Mapping[str, Any]] = None,
                 seed: Optional[int] = None) -> dict:
    """Identify a preset's loading system on the virtual set-up and write the results.

    Parameters
    ----------
    lab_id : str
        Preset id (``vrths-benchmark``, ``jhu-4story``).
    out_dir : str or Path
        Where ``frf.csv`` (columns ``freq_hz, magnitude, phase_deg,
        coherence``), ``model.json`` (fitted numerator/denominator, the
        equivalent delay in ms) and ``bode.png`` go.
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    seed : int, optional
        Seed of the excitation; for a preset with parameter uncertainty, also
        the drawn plant (as ``rehearse --seed``).

    Returns
    -------
    dict
        ``lab``, ``channel``, ``numerator``, ``denominator``,
        ``equivalent_delay_ms``, ``mean_phase_delay_ms``, ``fit_error_pct``,
        ``files`` (paths) and the lab's extra figures.

    Raises
    ------
    InputError
        For an unknown lab or parameter, or a lab without identification.
    """
    from vlab.params import ParamSet
    preset, hook, _ = _hooks(lab_id)
    if hook is None:
        raise InputError(f"lab {lab_id!r} has no virtual identification yet; available for: "
                         + ", ".join(_identifiable()))
    p = ParamSet(preset.params, overrides)
    res = hook(p, seed)
    files = write_identification(lab_id, res, out_dir)
    num, den = _tf_lists(res["model"])
    summary = {"lab": lab_id, "channel": res.get("channel"), "numerator": num,
               "denominator": den, "equivalent_delay_ms": 1e3 * res["equivalent_delay_s"],
               "mean_phase_delay_ms": 1e3 * res["delay_s"],
               "fit_error_pct": res["fit_error_pct"], "files": files}
    for key in ("closed_form_error_pct", "plant"):
        if key in res:
            summary[key] = res[key]
    return summary


def stability_lab(lab_id: str, overrides: Optional[Mapping[str, Any]] = None,
                  compensator: Any = None, seed: Optional[int] = None,
                  n_samples: int = 200, scheduler: Optional[str] = None) -> dict:
    """Predicted stability of a preset's partition with its loading system.

    Parameters
    ----------
    lab_id : str
        Preset id.
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    compensator : str or Compensator, optional
        The compensation planned (default: the preset's).
    seed : int, optional
        Seed of the Monte Carlo draws (and of a drawn plant, as ``rehearse --seed``).
    n_samples : int
        Monte Carlo draws under the preset's parameter uncertainty (≥ 2).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask scheduler: the Monte Carlo draws run
        on its workers (:func:`vlab.cases.run_cases`), with the same figures.

    Returns
    -------
    dict
        At least ``critical_delay_ms``, ``critical_frequency_hz``,
        ``expected_delay_ms`` (the loading system's delay with the compensator,
        measured on the virtual set-up: phase delay of the compensated loop at
        the critical frequency), ``stable`` (expected < critical),
        ``margin_ms`` (critical − expected), ``delay_ratio`` and
        ``monte_carlo`` (spread of the critical and expected delays and the
        probability of instability; None when the preset declares no
        uncertainty), plus ``analysis`` describing the method.

    Raises
    ------
    InputError
        For an unknown lab, parameter or compensator, or ``n_samples < 2``.
    """
    from vlab.params import ParamSet
    if int(n_samples) != n_samples or n_samples < 2:
        raise InputError(f"n_samples={n_samples!r}: expected a whole number >= 2")
    preset, _, hook = _hooks(lab_id)
    if hook is None:
        raise InputError(f"lab {lab_id!r} has no stability prediction yet; available for: "
                         + ", ".join(_stability_labs()))
    p = ParamSet(preset.params, overrides)
    if scheduler is None:
        return hook(p, compensator, seed, int(n_samples))
    from vlab.cluster import check_address
    return hook(p, compensator, seed, int(n_samples), scheduler=check_address(scheduler))


def _identifiable() -> list[str]:
    from vlab.labs import PRESET_IDS
    return [i for i in PRESET_IDS if _hooks(i)[1] is not None]


def _stability_labs() -> list[str]:
    from vlab.labs import PRESET_IDS
    return [i for i in PRESET_IDS if _hooks(i)[2] is not None]


# ---------------------------------------------------------------------------
# jhu-4story hooks (force-based partition)
# ---------------------------------------------------------------------------
JHU_IDENTIFICATION_S = 40.0
JHU_FORCE_RMS_N = 100.0
JHU_BAND_HZ = (0.0, 50.0)
JHU_FIT_BAND_HZ = (0.5, 50.0)


def _jhu_force_loop_run(p, target: np.ndarray, compensator=None, seed: int = 1) -> np.ndarray:
    """Run jhu-4story's force loop (table held at rest) on a force target; return the load cell."""
    from vlab.controllers.base import Compensator, PlantModel
    from vlab.labs import jhu_4story as jhu
    dt, _ = jhu.loop_steps(p)
    dsg, _ = jhu.design(p)
    n = len(target)
    if compensator is None:
        compensator = Compensator()
        compensator.reset(PlantModel(dt=dt))
    else:
        compensator.reset(jhu.force_plant_model(p, dsg))
    loading = jhu.TableForceLoading(p, np.zeros(n + 1), compensator, dsg, n,
                                    np.random.default_rng(seed))
    loading.disp_ref = np.zeros(n + 1)
    loading.vel_ref = np.zeros(n + 1)
    targets = np.zeros(2)
    out = np.empty(n)
    for k in range(n):
        targets[1] = target[k]
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        out[k] = loading.f_meas
    return out


def jhu_identify(p, seed: Optional[int] = None) -> dict:
    """Identify jhu-4story's closed force loop (force command → load cell) with the specimen.

    The force actuator under its designed C_f + C_D, the table servo holding
    the table at rest, band-limited white noise (0–50 Hz, 100 N RMS, 40 s) on
    the force command; H1 at 0.25 Hz resolution; a rational fit of degrees
    2/4 over 0.5–50 Hz (2/2, then 0/2 if that fails).

    Parameters
    ----------
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 12345 by default.

    Returns
    -------
    dict
        As :func:`vlab.labs.vrths_benchmark.identify`.
    """
    from vlab import identification as ident
    from vlab.labs import jhu_4story as jhu
    dt, _ = jhu.loop_steps(p)
    s = 12345 if seed is None else int(seed)
    n = int(round(JHU_IDENTIFICATION_S / dt))
    f_hi = min(JHU_BAND_HZ[1], 0.45 / dt)
    r = ident.band_limited_noise(n, dt, f_hi, rms=JHU_FORCE_RMS_N, seed=s)
    fm = _jhu_force_loop_run(p, r, None, s + 1)
    nper = int(2 ** round(math.log2(4.0 / dt)))
    frf = ident.h1_frf(r, fm, dt, nperseg=nper, fmax=min(100.0, 0.45 / dt))
    lo, hi = JHU_FIT_BAND_HZ[0], min(JHU_FIT_BAND_HZ[1], 0.9 * f_hi)
    best = None
    for nn, nd in ((2, 4), (2, 2), (0, 2)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tf = ident.fit_transfer_function(frf, nn, nd, fmin=lo, fmax=hi)
        err = ident.fit_error_pct(frf, tf, lo, hi)
        if best is None or (err < best[1] and not caught):
            best = (tf, err)
        if err < 5.0 and not caught:
            break
    tf, err = best
    band = frf.band(0.5, 5.0)
    delay = float(np.average([ident.phase_delay(frf, f) for f in band.freq_hz],
                             weights=band.coherence))
    return {"frf": frf, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(frf, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "force",
            "input": "force command f_c, N", "output": "load-cell force f_m, N",
            "excitation": {"kind": "band-limited white noise", "band_hz": [0.0, f_hi],
                           "rms_n": JHU_FORCE_RMS_N, "duration_s": JHU_IDENTIFICATION_S,
                           "seed": s}}


def jhu_interface_impedance(p):
    """``Q(s)`` of jhu-4story: the computed storeys seen from floor 1 through the force.

    ``f = −Q(s) x_1`` with ``Q(s) = s² (k + c s) [D_c(s)⁻¹ M_c ι]_1`` (module
    docstring), for the storeys above the physical one.

    Parameters
    ----------
    p : ParamSet
        jhu-4story parameters.

    Returns
    -------
    callable
        ``Q(s)`` for complex ``s`` (array), N/m.
    """
    from vlab.hybrid.structure import shear_building
    from vlab.labs import jhu_4story as jhu
    m, k, c = (p["structure.storey_mass"], p["structure.storey_stiffness"],
               p["structure.storey_damping"])
    nc = jhu.N_STOREYS - 1
    comp = shear_building([m] * nc, [k] * nc, [c] * nc)
    M, C, K = comp.M, comp.C, comp.K
    b = M @ comp.iota

    def q(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        y = np.linalg.solve(D, np.broadcast_to(b, (s.size, nc))[..., None])[:, 0, 0]
        return (k + c * s) * s * s * y

    return q


def jhu_stability(p, compensator=None, seed: Optional[int] = None,
                  n_samples: int = 200, scheduler: Optional[str] = None) -> dict:
    """Delay stability of jhu-4story's force-based partition (module docstring).

    Critical delay of ``D_p + e^{−sτ} Q = 0`` (an ideal force actuator with a
    pure delay); the expected delay is the phase delay, at the critical
    frequency, of the force loop with the chosen compensator, measured on the
    virtual set-up (force target: band-limited noise 0.3–15 Hz, 100 N RMS,
    30 s). With the identified closed force loop ``G_f`` (no compensator) the
    margin is also checked directly: the extra pure delay that
    ``D_p + e^{−sτ} G_f Q = 0`` tolerates (``delay_margin_with_plant_ms``).

    Parameters
    ----------
    p : ParamSet
    compensator : str, Compensator or None
        Force-channel compensator (default: the preset's).
    seed : int, optional
        Seed of the measurement's excitation.
    n_samples : int
        Unused: the preset declares no parameter uncertainty (``monte_carlo``
        is None).
    scheduler : str, optional
        Unused: there is no Monte Carlo to distribute.

    Returns
    -------
    dict
        See :func:`stability_lab`.
    """
    from vlab import identification as ident
    from vlab.labs import get_preset
    from vlab.labs import jhu_4story as jhu
    from vlab.stability import critical_delay_interface
    preset = get_preset("jhu-4story")
    comp = compensator_factory(preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    m, k, c = (p["structure.storey_mass"], p["structure.storey_stiffness"],
               p["structure.storey_damping"])
    q = jhu_interface_impedance(p)
    tau, f_cr = critical_delay_interface([[m]], [[c]], [[k]], 0, q)
    dt, _ = jhu.loop_steps(p)
    s = 21 if seed is None else int(seed)
    n = int(round(30.0 / dt))
    target = ident.band_limited_noise(n, dt, 15.0, rms=JHU_FORCE_RMS_N, f_lo=0.3, seed=s)
    measured = _jhu_force_loop_run(p, target, None if name == "none" else comp, s + 1)
    fig = loop_delay_figures(target, measured, dt, f_cr, skip_s=2.0)
    ident_res = jhu_identify(p, None)
    gf = ident_res["model"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        extra, _ = critical_delay_interface(
            [[m]], [[c]], [[k]], 0,
            lambda sv: q(sv) * ident._evaluate(gf, np.imag(sv) / (2 * np.pi)))
    unstable0 = any("unstable root" in str(w.message) for w in caught)
    return {
        "lab": "jhu-4story",
        "analysis": "force-based partition: D_p(s) + e^{-s tau} G_f(s) Q(s) = 0, D_p the "
                    "physical storey, Q(s) = s^2 (k + c s) [D_c^-1 M_c iota]_1 the computed "
                    "storeys driven by floor 1's acceleration; pure delay on the interface "
                    "force (vlab.stability.critical_delay_interface, callable impedance)",
        "compensator": name,
        **delay_verdict(tau, f_cr, fig, "force loop"),
        "delay_margin_with_plant_ms": 0.0 if unstable0 else 1e3 * extra,
        "stable_with_plant_model": not unstable0,
        "plant_model": "closed force loop identified on the virtual set-up (uncompensated)",
        "monte_carlo": None,
        "monte_carlo_note": "jhu-4story declares no parameter uncertainty",
    }


_LOCAL_HOOKS = {"jhu-4story": (jhu_identify, jhu_stability)}
