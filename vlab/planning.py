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

A lab offers them as :meth:`vlab.labs.kind.LabKind.identify` and
:meth:`~vlab.labs.kind.LabKind.stability` (jhu-4story's, for example, in
:mod:`vlab.labs.jhu_4story.analysis`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from vlab import strict_json
from vlab.errors import InputError

__all__ = ["identify_lab", "stability_lab", "write_identification", "loop_delay_figures",
           "summarise_samples", "compensator_factory", "with_any_delay_flag"]


# ---------------------------------------------------------------------------
# Shared helpers
# ---------------------------------------------------------------------------
#: seconds of the planned test ``vlab stability`` rehearses after its prediction
CLOSED_LOOP_CHECK_S = 2.0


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
    from vlab.identification import bode_grid, bode_plot
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frf, model = result["frf"], result["model"]
    if result.get("pairs"):
        p_csv = _pairs_csv(result["pairs"], out / "frf.csv")
    else:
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
    for key in ("closed_form_error_pct", "plant", "excitation", "assumptions"):
        if key in result:
            doc[key] = result[key]
    if result.get("pairs"):
        doc["frf_columns"] = ("frf.csv: freq_hz, then for every INPUT->OUTPUT pair its "
                              "magnitude (output unit per input unit), phase_deg and coherence "
                              "(multiple coherence of the output with every excitation)")
        doc["pairs"] = list(result["pairs"])
    p_json = out / "model.json"
    p_json.write_text(strict_json.dumps(doc, indent=2))
    band = result.get("fit_band_hz") or [None, None]
    if result.get("pairs") and len(result["pairs"]) > 1:
        pairs = result["pairs"]
        fitted = next((k for k, v in pairs.items() if v is frf), None)
        p_png = bode_grid(pairs, out / "bode.png", model, fitted,
                          title=f"{lab_id}: H1 and coherence of every pair\n(model fitted "
                                f"to {fitted or list(pairs)[0]})",
                          fmin=band[0], fmax=band[1])
    else:
        p_png = bode_plot(frf, model, out / "bode.png",
                          title=f"{lab_id}: {result.get('channel')} (H1 and fitted model)",
                          labels=["fitted model"], fmin=band[0], fmax=band[1])
    return {"frf": str(p_csv), "model": str(p_json), "bode": str(p_png)}


def _pairs_csv(pairs: Mapping[str, Any], path: Path) -> Path:
    """``frf.csv`` with one column group per input–output pair (one frequency grid)."""
    import csv
    frfs = list(pairs.values())
    header, cols = ["freq_hz"], [frfs[0].freq_hz]
    for name, frf in pairs.items():
        header += [f"{name}.magnitude", f"{name}.phase_deg", f"{name}.coherence"]
        cols += [frf.magnitude, frf.phase_deg, frf.coherence]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*cols):
            w.writerow([f"{v:.10g}" for v in row])
    return path


# ---------------------------------------------------------------------------
# Public drivers
# ---------------------------------------------------------------------------
def identify_lab(lab_id: str, out_dir, overrides: Optional[Mapping[str, Any]] = None,
                 seed: Optional[int] = None) -> dict:
    """Identify a preset's loading system on the virtual set-up and write the results.

    Parameters
    ----------
    lab_id : str or Preset
        Preset id or lab file (any lab whose kind offers identification).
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
    from vlab.labs import LabKind, get_preset
    from vlab.params import ParamSet
    preset = get_preset(lab_id)
    if not preset.kind.offers(LabKind.identify):
        raise InputError(f"lab {preset.id!r} has no virtual identification yet; available for: "
                         + ", ".join(_offering(LabKind.identify)))
    p = ParamSet(preset.params, overrides)
    res = preset.kind.identify(p, seed)
    if not res.get("assumptions") and preset.kind.identify_assumptions:
        res["assumptions"] = preset.kind.identify_assumptions
    lab_id = preset.id
    files = write_identification(lab_id, res, out_dir)
    num, den = _tf_lists(res["model"])
    summary = {"lab": lab_id, "channel": res.get("channel"), "numerator": num,
               "denominator": den, "equivalent_delay_ms": 1e3 * res["equivalent_delay_s"],
               "mean_phase_delay_ms": 1e3 * res["delay_s"],
               "fit_error_pct": res["fit_error_pct"], "files": files}
    for key in ("closed_form_error_pct", "plant", "assumptions"):
        if key in res:
            summary[key] = res[key]
    return summary


def stability_lab(lab_id: str, overrides: Optional[Mapping[str, Any]] = None,
                  compensator: Any = None, seed: Optional[int] = None,
                  n_samples: int = 200, scheduler: Optional[str] = None,
                  closed_loop_s: float = CLOSED_LOOP_CHECK_S) -> dict:
    """Predicted stability of a preset's partition with its loading system, then checked.

    The prediction is the lab's (a linear partition with one pure delay, the
    compensator measured on the loading system over the motion's band). What
    it cannot see — a compensator's gain near the Nyquist frequency fed back
    through the specimen's inertia, the integrator's own discretisation, a
    nonlinearity — the closed-loop check does: the planned test itself
    (default motion, these parameters and compensator, the seed's noise) is
    rehearsed for ``closed_loop_s`` seconds. If that run stops (an interlock
    or a divergence), the verdict is unstable whatever the prediction said,
    and ``closed_loop_check`` says when and why.

    Parameters
    ----------
    lab_id : str or Preset
        Preset id or lab file.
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
    closed_loop_s : float
        Seconds of the planned test rehearsed as the closed-loop check (0: none).

    Returns
    -------
    dict
        At least ``critical_delay_ms``, ``critical_frequency_hz``,
        ``expected_delay_ms`` (the loading system's delay with the compensator,
        measured on the virtual set-up: phase delay of the compensated loop at
        the critical frequency), ``stable`` (expected < critical),
        ``margin_ms`` (critical − expected), ``delay_ratio`` and
        ``monte_carlo`` (spread of the critical and expected delays and the
        probability of instability over the draws evaluated, ``n_failed`` and
        ``failed``: ``[{"draw": i, "reason": ...}]`` for draws that could not be
        evaluated; None when the preset declares no uncertainty), plus
        ``analysis`` describing the method, and ``closed_loop_check``
        (``duration_s``, ``status``, ``abort_reason``, ``predicted_stable``:
        the prediction's own verdict; None when ``closed_loop_s`` is 0).

    Raises
    ------
    InputError
        For an unknown lab, parameter or compensator, or ``n_samples < 2``.
    """
    from vlab.labs import LabKind, get_preset
    from vlab.params import ParamSet
    if int(n_samples) != n_samples or n_samples < 2:
        raise InputError(f"n_samples={n_samples!r}: expected a whole number >= 2")
    if not (math.isfinite(closed_loop_s) and closed_loop_s >= 0):
        raise InputError(f"closed-loop check {closed_loop_s!r} s: expected a duration >= 0 s "
                         "(0: no check)")
    preset = get_preset(lab_id)
    if not preset.kind.offers(LabKind.stability):
        raise InputError(f"lab {preset.id!r} has no stability prediction yet; available for: "
                         + ", ".join(_offering(LabKind.stability)))
    p = ParamSet(preset.params, overrides)
    if scheduler is None:
        res = preset.kind.stability(p, compensator, seed, int(n_samples))
    else:
        from vlab.cluster import check_address
        res = preset.kind.stability(p, compensator, seed, int(n_samples),
                                    scheduler=check_address(scheduler))
    if not res.get("assumptions") and preset.kind.stability_assumptions:
        res["assumptions"] = preset.kind.stability_assumptions
    res["closed_loop_check"] = (closed_loop_check(preset, overrides, compensator, seed,
                                                  closed_loop_s, bool(res["stable"]))
                                if closed_loop_s > 0 else None)
    if res["closed_loop_check"] and res["closed_loop_check"]["status"] != "completed":
        res["stable"] = False
    return with_any_delay_flag(res)


def closed_loop_check(preset, overrides, compensator, seed, duration_s: float,
                      predicted_stable: bool) -> dict:
    """The planned test rehearsed for ``duration_s`` (default motion): did it run?

    Parameters
    ----------
    preset : Preset
    overrides : mapping or None
    compensator : str, Compensator or None
    seed : int or None
    duration_s : float
        Seconds rehearsed (the default motion's first seconds, at its PGA).
    predicted_stable : bool
        The linear prediction's verdict (recorded beside the check's).
    """
    from vlab.rehearsal import rehearse
    run = rehearse(preset, duration=duration_s, compensator=compensator, seed=seed,
                   overrides=overrides).report
    return {"duration_s": float(duration_s), "status": run["status"],
            "abort_reason": run.get("abort_reason"), "predicted_stable": predicted_stable}


def with_any_delay_flag(res: dict) -> dict:
    """``res`` with ``stable_for_any_delay`` stated (a hook may set it with its reason).

    No finite critical delay (``critical_delay_ms`` infinite, ``null`` in
    JSON: :mod:`vlab.strict_json`) means no delay destabilises the partition,
    unless the hook says the loop is unstable already at zero delay.

    Parameters
    ----------
    res : dict
        What a lab's ``stability`` hook returned.
    """
    if "stable_for_any_delay" not in res:
        tau = res.get("critical_delay_ms")
        res["stable_for_any_delay"] = bool(tau is not None and math.isinf(tau) and tau > 0
                                           and not res.get("note"))
    return res


def _offering(capability) -> list[str]:
    """The presets that offer ``capability`` (a method of :class:`~vlab.labs.kind.LabKind`)."""
    from vlab.labs import PRESET_IDS, get_preset
    return [i for i in PRESET_IDS if get_preset(i).kind.offers(capability)]
