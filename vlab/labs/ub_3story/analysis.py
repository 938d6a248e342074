"""The seed's frequency-response comparison (figures and plots) of ub-3story's five cases."""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np

from vlab.params import ParamSet

#: the broadband excitation of the seed's comparison: band-limited white noise, 120 s, 0.03 g RMS
FRF_MOTION = "synthetic:white-noise?duration=120&f_low=0.3&f_high=20&rms_g=0.03&seed=7"


def _preset():
    from vlab.labs import get_preset
    return get_preset("ub-3story")


def whole_structure(p: ParamSet):
    """The whole shear building of the shipped lab file at ``p`` (its parameters)."""
    return _preset().kind.whole_structure(p)


def whole_structure_frf(p: ParamSet, freq_hz: np.ndarray) -> np.ndarray:
    """Absolute-acceleration transmissibility ``ü_i/ü_g`` of the whole structure.

    ``H(ω) = ι + ω² (K − ω² M + jω C)⁻¹ M ι`` (from ``M ẍ + C ẋ + K x = −M ι ü_g``
    with ``ẍ = −ω² x`` and ``ü = ẍ + ι ü_g``).

    Parameters
    ----------
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz.

    Returns
    -------
    ndarray, shape (nf, n_floors), complex
    """
    s = whole_structure(p)
    out = np.zeros((len(freq_hz), s.n_dof), complex)
    Mi = s.M @ s.iota
    for j, f in enumerate(np.asarray(freq_hz, float)):
        w = 2 * np.pi * f
        out[j] = s.iota + w * w * np.linalg.solve(s.K - w * w * s.M + 1j * w * s.C, Mi)
    return out


def acceleration_frf(record, dt: float, floor: int, nperseg: Optional[int] = None,
                     prefix: str = "hybrid"):
    """H1 estimate of ``ü_floor/ü_g`` from a run's histories.

    Parameters
    ----------
    record : vlab.record.Record
        The run's record (``ground_acc``, the test's motion, and
        ``{prefix}.floor{floor}.abs_acc``).
    dt : float
        Loop step, s.
    floor : int
        1-based floor.
    nperseg : int, optional
        Welch segment length (default ``round(16.384/dt)`` samples, 0.061 Hz,
        at most the record).
    prefix : str
        ``hybrid`` or ``reference`` (the whole structure, exact, same record).

    Returns
    -------
    vlab.identification.FrequencyResponse
    """
    from vlab.identification import h1_frf
    if nperseg is None:
        nperseg = int(round(16.384 / dt))
    return h1_frf(record["ground_acc"], record[f"{prefix}.floor{floor}.abs_acc"], dt,
                  nperseg=min(nperseg, record.n), fmax=20.0)


def frequency_response_figures(runs: Mapping[str, object], p: ParamSet, floor: int,
                               fmin: float = 1.0, fmax: float = 10.0,
                               grid_hz: Sequence[float] = tuple(range(1, 11)),
                               nperseg: Optional[int] = None) -> dict:
    """Figures of the seed's comparison: each run's acceleration FRF against the whole structure.

    Every run's FRF is estimated (H1, Welch) from its histories; the whole
    structure enters twice: exactly (closed form, :func:`whole_structure_frf`)
    and through the *same* estimator applied to its exact simulation on the
    same record (``reference`` columns), which carries the same resolution
    bias at the lightly damped peaks. ``rms_error_pct`` compares with the
    latter, ``rms_error_vs_exact_pct`` with the former.

    Parameters
    ----------
    runs : mapping
        ``{label: Result}`` (:class:`vlab.rehearsal.Result` of a ub-3story run).
    p : ParamSet
        Parameters of the whole structure (all runs must share it).
    floor : int
        1-based floor whose absolute acceleration is compared.
    fmin, fmax : float
        Band of the comparison, Hz.
    grid_hz : sequence of float
        Frequencies at which the amplitudes are tabulated, Hz.
    nperseg : int, optional
        Welch segment length (see :func:`acceleration_frf`).

    Returns
    -------
    dict
        ``{"floor", "band_hz", "grid_hz", "whole": {...}, "whole (simulated)": {...},
        label: {...}}``; each entry has ``freq_hz``, ``amplitude`` (``|H|``,
        dimensionless), ``grid`` (amplitudes at ``grid_hz``) and ``peaks``
        (``[(f_Hz, |H|), …]``, the maxima near the whole structure's modes in
        the band); runs also ``rms_error_pct``, ``rms_error_vs_exact_pct`` (RMS
        deviation of ``|H|`` over the band, % of the whole's RMS ``|H|``) and
        ``coherence_min``.
    """
    from vlab.hybrid.structure import damped_modes
    grid = np.asarray(grid_hz, float)
    s = whole_structure(p)
    f_modes, _ = damped_modes(s.M, s.C, s.K)
    modes = [float(f) for f in f_modes if fmin <= f <= fmax]
    fine = np.linspace(fmin, fmax, 901)
    whole_fine = np.abs(whole_structure_frf(p, fine)[:, floor - 1])

    def peaks(freq, amp):
        out = []
        for fm in modes:
            sel = (freq >= 0.85 * fm) & (freq <= 1.15 * fm)
            if np.any(sel):
                k = int(np.argmax(np.where(sel, amp, -np.inf)))
                out.append((round(float(freq[k]), 3), round(float(amp[k]), 3)))
        return out

    def rms_dev(a, b):
        return round(float(100 * np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2))), 3)

    figs = {"floor": floor, "band_hz": [fmin, fmax], "grid_hz": grid.tolist(),
            "whole": {"freq_hz": fine, "amplitude": whole_fine,
                      "grid": [round(float(v), 3) for v in np.abs(
                          whole_structure_frf(p, grid)[:, floor - 1])],
                      "peaks": peaks(fine, whole_fine)}}
    for label, res in runs.items():
        dt = res.report["timing"]["dt_control_s"]
        frf = acceleration_frf(res.record, dt, floor, nperseg)
        ref = acceleration_frf(res.record, dt, floor, nperseg, prefix="reference")
        sel = (frf.freq_hz >= fmin) & (frf.freq_hz <= fmax)
        f, amp, amp_ref = frf.freq_hz[sel], np.abs(frf.H[sel]), np.abs(ref.H[sel])
        exact = np.abs(whole_structure_frf(p, f)[:, floor - 1])
        if "whole (simulated)" not in figs:
            figs["whole (simulated)"] = {"freq_hz": f, "amplitude": amp_ref,
                                         "grid": [round(float(v), 3) for v in
                                                  np.interp(grid, f, amp_ref)],
                                         "peaks": peaks(f, amp_ref),
                                         "rms_error_vs_exact_pct": rms_dev(amp_ref, exact)}
        figs[label] = {"freq_hz": f, "amplitude": amp,
                       "grid": [round(float(v), 3) for v in np.interp(grid, f, amp)],
                       "peaks": peaks(f, amp),
                       "rms_error_pct": rms_dev(amp, amp_ref),
                       "rms_error_vs_exact_pct": rms_dev(amp, exact),
                       "coherence_min": round(float(np.min(frf.coherence[sel])), 4)}
    return figs


_FIG_KEYS = ("whole", "whole (simulated)", "floor", "band_hz", "grid_hz")


def plot_frequency_responses(figs: dict, path, title: str = "") -> None:
    """Plot :func:`frequency_response_figures` as the seed's figure (PNG).

    Parameters
    ----------
    figs : dict
        From :func:`frequency_response_figures`.
    path : str or Path
        Output file.
    title : str
        Figure title.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.plot(figs["whole"]["freq_hz"], figs["whole"]["amplitude"], "k-", lw=2.4,
            label="whole structure (exact)")
    if "whole (simulated)" in figs:
        w = figs["whole (simulated)"]
        ax.plot(w["freq_hz"], w["amplitude"], "k--", lw=1.4,
                label="whole structure (simulated, same estimator)")
    for label, v in figs.items():
        if label in _FIG_KEYS:
            continue
        ax.plot(v["freq_hz"], v["amplitude"], lw=1.0, label=label)
    ax.set_xlim(*figs["band_hz"])
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"|ü{figs['floor']} / ü_g|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"ub-3story: absolute acceleration of floor {figs['floor']}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def seed_comparison(ideal: bool = False, motion: str = FRF_MOTION, duration: Optional[float] = None,
                    floor: int = 3, seed: int = 1, overrides: Optional[Mapping] = None,
                    compensator=None, png=None, nperseg: Optional[int] = None
                    ) -> tuple[dict, dict]:
    """Run the seed's five cases and compare their acceleration FRFs with the whole structure.

    Parameters
    ----------
    ideal : bool
        Ideal or realistic loading system.
    motion : str
        Broadband excitation (default :data:`FRF_MOTION`: band-limited white
        noise, 120 s, 0.03 g RMS).
    duration : float, optional
        Cut the motion, s.
    floor : int
        Floor compared (default the roof).
    seed : int
        Seed of the noise.
    overrides : mapping, optional
        Further ``--set`` values shared by the five runs.
    compensator : str, optional
        Actuator compensator.
    png : str or Path, optional
        Write the figure there.
    nperseg : int, optional
        Welch segment length (see :func:`acceleration_frf`).

    Returns
    -------
    (figures, results) : tuple of dict
        :func:`frequency_response_figures` of the runs labelled ``case 1`` …
        ``case 5``, and the :class:`vlab.rehearsal.Result` of each.
    """
    from vlab.hybrid.unified import SEED_CASES
    from vlab.rehearsal import rehearse
    results = {}
    for case, s in SEED_CASES.items():
        ov = dict(overrides or {})
        ov.update({"partition.alpha_m": s.alpha_m, "partition.alpha_l": s.alpha_l,
                   "partition.alpha_p": s.alpha_p})
        results[f"case {case}"] = rehearse("ub-3story", motion=motion, duration=duration,
                                           overrides=ov, ideal=ideal, seed=seed,
                                           compensator=compensator)
    p = ParamSet(_preset().params, overrides)
    figs = frequency_response_figures(results, p, floor, nperseg=nperseg)
    if png is not None:
        plot_frequency_responses(figs, png, "ub-3story: the seed's five cases, "
                                 + ("ideal" if ideal else "realistic") + " loading")
    return figs, results
