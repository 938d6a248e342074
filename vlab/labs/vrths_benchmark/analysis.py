"""The benchmark's evaluation criteria, the lab's report entries and the identified plant
(``vlab identify``).
"""

from __future__ import annotations

import numpy as np

from vlab.params import ParamSet

from .parameters import ACTUATORS, shipped_lab
from .plant import _plant_for_seed, plant_tf
from .commissioning import identified_plant


def benchmark_criteria(record, dt: float) -> dict:
    """The benchmark's evaluation criteria J1–J9 (Silva et al. 2020; LABS.md).

    J1: lag of the measured ``x_m`` behind the desired ``x_d`` displacement
    maximising their cross-correlation, ms; J2 = 100·σ(x_m − x_d)/σ(x_d);
    J3 = 100·max|x_m − x_d|/max|x_d|; J4/J5, J6/J7, J8/J9: the same two
    normalised errors of the hybrid displacement of DOFs 1, 2, 3 (the
    numerical substructure's) against the reference structure, %.

    Parameters
    ----------
    record : vlab.record.Record
        A finished run (with :func:`outputs` added).
    dt : float
        Loop step, s.

    Returns
    -------
    dict
        ``{"J1": …, …, "J9": …}`` (ms for J1, % otherwise).
    """
    from vlab import metrics
    xd, xm = record["actuator.target"], record["actuator.measured"]
    out = {"J1": 1e3 * metrics.delay_by_xcorr(xd, xm, dt),
           "J2": metrics.sigma_error_pct(xm, xd), "J3": metrics.max_error_pct(xm, xd)}
    for i, (js, jm) in enumerate((("J4", "J5"), ("J6", "J7"), ("J8", "J9"))):
        h, r = record[f"hybrid.floor{i + 1}.disp"], record[f"reference.floor{i + 1}.disp"]
        out[js] = metrics.sigma_error_pct(h, r)
        out[jm] = metrics.max_error_pct(h, r)
    return {k: round(float(v), 4) for k, v in out.items()}


def extra_report(p: ParamSet, record, ideal: bool, lab=None) -> dict:
    """``{"benchmark": {"J1": …, …, "J9": …}}`` for report.json.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    record : vlab.record.Record
        The finished run, with :func:`outputs` added.
    ideal : bool
        Whether the run was ideal (the criteria are the same).
    lab : DisplacementLab, optional
        Default: the preset's.
    """
    dt, _ = (lab or shipped_lab()).loop_steps(p)
    return {"benchmark": benchmark_criteria(record, dt)}


def identify(p: ParamSet, seed: int | None = None, lab=None) -> dict:
    """Identify the loading system with the specimen attached (``vlab identify``).

    Parameters
    ----------
    p : ParamSet
    seed : int, optional
        With a seed the identified set-up is the plant ``rehearse --seed`` draws
        from the published uncertainty (and the excitation is seeded by it);
        nominal otherwise (``uncertainty.mode`` is honoured).
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    dict
        ``frf`` (FrequencyResponse), ``model`` (control.TransferFunction),
        ``delay_s`` (mean phase delay 0.5–5 Hz), ``equivalent_delay_s``
        (phase slope 0.5–10 Hz), ``fit_error_pct``, ``fit_band_hz``,
        ``channel``, ``input``, ``output``, ``plant`` (the parameters of the
        set-up) and ``closed_form_error_pct`` (largest relative deviation of
        the estimate from the benchmark's ``G(s)`` of that plant, 0.5–30 Hz).
    """
    from vlab.identification import _evaluate
    pp = _plant_for_seed(p, seed, lab)
    s = 4096 if seed is None else int(seed)
    ident = identified_plant(p, pp, s, lab)
    band = ident.frf.band(0.5, 30.0)
    g = _evaluate(plant_tf(pp), band.freq_hz)
    dev = float(np.max(np.abs(band.H - g) / np.abs(g))) * 100
    return {"frf": ident.frf, "model": ident.tf, "delay_s": ident.delay_s,
            "equivalent_delay_s": ident.equivalent_delay_s,
            "fit_error_pct": ident.fit_error_pct, "fit_band_hz": list(ident.fit_band_hz),
            "channel": ACTUATORS[0], "input": "command displacement x_c, m",
            "output": "LVDT displacement x_m, m", "plant": pp.as_dict(),
            "closed_form_error_pct": dev}
