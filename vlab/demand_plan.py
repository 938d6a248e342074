"""Plan before lab time: predicted demand on every limit, the governing one, the largest safe scale.

What ``vlab plan LAB`` does (and the warning ``vlab rehearse`` prints before
running). Not to be confused with :mod:`vlab.planning`, which holds the
virtual identification of the loading system and the delay-stability
prediction (``vlab identify``, ``vlab stability``); this module reuses the
latter for the plan's stability margin.

From the *reference simulation* of the whole structure with the lab's device
models (the MR dampers and their command law at Lehigh, the linearised
insulator at Berkeley, the shake-table reference filter where a table moves)
and the loading system's capacities, every limit of the loading system and of
the specimen gets a demand history:

* per actuator or table: **stroke** (piston position), **velocity**,
  **force** (what the actuator must push: the specimen's inertia, damping,
  restoring and device forces, the table's platform and friction), and
  **oil flow**: the flow the servo-valve would need at no load to deliver
  ``A·|v|`` against the load pressure, ``A·|v| / √(1 − sgn(v)·F/(A·P_s))``
  (the valve law of :mod:`vlab.loading.hydraulics`), against its rated flow;
* of the specimen: the Lehigh frame's **interstorey drift** (``limits.drift``,
  23 mm: the rehearsal's interlock), the Berkeley insulator's **base strain**
  (``insulator.failure_strain``).

A demand's ratio is its peak over its capacity; the **governing** limit has
the largest ratio. ``max_safe_scale`` is the largest factor on the given
(applied) motion that keeps every ratio ≤ 1: the responses of a linear lab
scale with the motion, but the derived demands do not all do (Coulomb
friction, the valve's pressure drop), and a nonlinear lab's response does not
(MR dampers): the scale is *searched* — secant steps on the log of the
largest ratio, then bisection, each step one reference simulation
(:func:`max_safe_scale`) — to 0.5 % on the scale.

The stability margin of the partition with the lab's compensator comes from
:func:`vlab.planning.stability_lab` where the lab has a prediction (linear
labs: it does not depend on the scale); when the margin is negative the safe
scale is 0, governed by ``stability``.

Predicted demands are those of the reference (ideal loading system: the
specimen follows the computed response exactly, nominal plant); the
rehearsal's include the tracking errors of the real loading system
(jhu-4story, vrths-benchmark: within 10 %, ``tests/test_demand_plan.py``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Optional

import numpy as np

from vlab import strict_json
from vlab.errors import InputError

G = 9.80665
#: relative tolerance of the search of the largest safe scale
SCALE_TOLERANCE = 0.005
#: reference simulations the search may use for a nonlinear lab
MAX_SEARCH_RUNS = 12


@dataclass
class Demand:
    """The demand history on one limit.

    Attributes
    ----------
    name : str
        ``CHANNEL.KIND`` (``act1.stroke``, ``table.oil_flow``, ``storey1.drift`` …).
    history : ndarray
        ``|demand|`` at every loop step from t = 0, in ``unit``.
    capacity : float
        The limit, in ``unit``.
    unit : str
    """

    name: str
    history: np.ndarray
    capacity: float
    unit: str

    @property
    def peak(self) -> float:
        """Largest demand over the record."""
        return float(np.max(self.history)) if self.history.size else 0.0

    @property
    def ratio(self) -> float:
        """Peak demand over capacity."""
        return self.peak / self.capacity


def actuator_demands(channel: str, spec, x: np.ndarray, v: np.ndarray,
                     f: np.ndarray) -> list[Demand]:
    """Stroke, velocity, force and oil-flow demands of one servo-hydraulic actuator.

    Parameters
    ----------
    channel : str
        Loading channel name.
    spec : HydraulicActuatorSpec
        Its capacities.
    x, v, f : ndarray
        Piston position (m), velocity (m/s) and the force it applies (N) at
        every loop step.

    Returns
    -------
    list of Demand
    """
    area, cap = spec.piston_area_m2, spec.force_capacity_n
    # the valve law Q = Q_max·x_v·√(1 − sgn(x_v)·P_L/P_s): the no-load flow a spool opening
    # must be rated for to give A·v against the load (x_v has the sign of v)
    headroom = np.maximum(1.0 - np.sign(v) * f / cap, 1e-4)
    flow = area * np.abs(v) / np.sqrt(headroom)
    return [Demand(f"{channel}.stroke", np.abs(x), spec.stroke_m, "m"),
            Demand(f"{channel}.velocity", np.abs(v), spec.velocity_capacity_m_s, "m/s"),
            Demand(f"{channel}.force", np.abs(f), cap, "N"),
            Demand(f"{channel}.oil_flow", flow, spec.rated_flow_m3_s, "m³/s")]


# ---------------------------------------------------------------------------
# the search and the plan
# ---------------------------------------------------------------------------
def worst(demands: list[Demand]) -> Demand:
    """The demand with the largest ratio.

    Parameters
    ----------
    demands : list of Demand
    """
    return max(demands, key=lambda d: d.ratio)


def max_safe_scale(demands: Callable[[float], list[Demand]], at_one: list[Demand], nonlinear: bool,
                   rel_tol: float = SCALE_TOLERANCE, max_runs: int = MAX_SEARCH_RUNS
                   ) -> tuple[float, list[Demand], int]:
    """The largest factor on the motion that keeps every demand within its capacity.

    Secant steps on ``log r(s)`` against ``log s`` (a proportional step
    ``s / r(s)`` from the first point; exact for a linear or power-law
    demand), nudged by ``rel_tol/2`` so that the crossing is bracketed at
    once, kept inside the bracket of safe and unsafe scales found so far and
    replaced by bisection when they leave it, until the bracket is within
    ``rel_tol``; the answer is the bracket's safe end.

    Parameters
    ----------
    demands : callable
        ``demands(scale) -> list of Demand``.
    at_one : list of Demand
        ``demands(1.0)``, already computed.
    nonlinear : bool
        Whether each call runs a simulation (limits the calls to ``max_runs``).
    rel_tol : float
        Relative width of the final bracket.
    max_runs : int
        Most calls of ``demands`` for a nonlinear lab.

    Returns
    -------
    (scale, demands_at_scale, calls) : tuple
    """
    r1 = worst(at_one).ratio
    if not r1 > 0:
        return math.inf, at_one, 0
    lo, lo_d, r_lo = (1.0, at_one, r1) if r1 <= 1.0 else (0.0, None, 0.0)
    hi, r_hi = (1.0, r1) if r1 > 1.0 else (math.inf, math.inf)
    last = [(1.0, r1)]
    runs = 0
    limit = max_runs if nonlinear else 200
    while runs < limit and not (hi < math.inf and lo > 0 and hi - lo <= rel_tol * lo):
        bracketed = hi < math.inf and lo > 0
        (s_a, r_a), (s_b, r_b) = ((lo, r_lo), (hi, r_hi)) if bracketed else \
            (last[-2] if len(last) > 1 else (0.0, 0.0), last[-1])
        # secant on log r against log s (exact for a power law; proportional with one point)
        slope = 1.0
        if s_a > 0 and r_a > 0 and s_a != s_b and r_a != r_b:
            slope = min(max(math.log(r_b / r_a) / math.log(s_b / s_a), 0.2), 5.0)
        guess = s_b * (1.0 / r_b) ** (1.0 / slope)
        # nudged by rel_tol/2 towards the side not yet found, or the wider part of the bracket,
        # so that the crossing is bracketed at once instead of approached from one side
        if not bracketed:
            guess *= 1.0 + 0.5 * rel_tol if hi == math.inf else 1.0 - 0.5 * rel_tol
        else:
            guess *= 1.0 - 0.5 * rel_tol if guess - lo > hi - guess else 1.0 + 0.5 * rel_tol
            if not lo < guess < hi:
                guess = 0.5 * (lo + hi)
        d = demands(guess)
        r = worst(d).ratio
        runs += 1
        last.append((guess, r))
        if r <= 1.0:
            if guess > lo:
                lo, lo_d, r_lo = guess, d, r
        elif guess < hi:
            hi, r_hi = guess, r
    if lo_d is None:
        lo_d = demands(lo) if lo > 0 else at_one
    return lo, lo_d, runs


def _scale_args(motion, pga_g, time_scale, duration):
    for value, opt, unit in ((pga_g, "--pga", "g"), (time_scale, "--time-scale", "-"),
                             (duration, "--duration", "s")):
        if value is not None and not value > 0:
            raise InputError(f"{opt} {value!r} {unit}: expected a positive number")


def _setup(lab: str, motion, pga_g, time_scale, duration, overrides, seed):
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    from vlab.rehearsal import loop_motion, neutral_lab_factors
    from vlab.labs import LabKind, PRESET_IDS
    preset = get_preset(lab)
    if not preset.kind.offers(LabKind.plan_demands):
        raise InputError(f"vlab plan: no demand prediction for {preset.id} yet; available for: "
                         + ", ".join(i for i in PRESET_IDS
                                     if get_preset(i).kind.offers(LabKind.plan_demands)))
    _scale_args(motion, pga_g, time_scale, duration)
    p = ParamSet(preset.params, neutral_lab_factors(preset, overrides))
    dt, _ = preset.kind.loop_steps(p)
    mot, on_loop = loop_motion(preset, motion, pga_g, time_scale, duration, seed, dt, overrides)
    ground = np.asarray(on_loop.acc, float)
    extra = float(p["motion.intensity"]) if "motion.intensity" in p.declared else 1.0
    return preset, p, dt, mot, ground, float(on_loop.pga_g) * extra


def _first_exceedance(demands: list[Demand], dt: float) -> Optional[dict]:
    first = None
    for d in demands:
        over = np.flatnonzero(d.history > d.capacity)
        if over.size and (first is None or over[0] < first[1]):
            first = (d.name, int(over[0]))
    if first is None:
        return None
    return {"limit": first[0], "time_s": round(first[1] * dt, 4)}


def predict_exceedance(lab: str, motion: Any = None, pga_g: Optional[float] = None,
                       time_scale: Optional[float] = None, duration: Optional[float] = None,
                       overrides: Optional[Mapping[str, Any]] = None,
                       seed: Optional[int] = None) -> Optional[str]:
    """One warning line when the plan predicts a limit will be exceeded, else None.

    One reference simulation at the requested level (no search): the first
    limit exceeded, when, and the safe scale estimated from the peak ratio
    (exact for a linear lab, ≈ for a nonlinear one). Labs without a
    predictor give None.

    Parameters
    ----------
    lab : str
        Preset id.
    motion, pga_g, time_scale, duration, overrides, seed
        As for :func:`vlab.rehearsal.rehearse`.
    """
    from vlab.labs import LabKind, get_preset
    if not get_preset(lab).kind.offers(LabKind.plan_demands):
        return None
    preset, p, dt, mot, ground, pga = _setup(lab, motion, pga_g, time_scale, duration,
                                             overrides, seed)
    predict, nonlinear = preset.kind.plan_demands(p, ground, dt)
    d = predict(1.0)
    first = _first_exceedance(d, dt)
    if first is None:
        return None
    gov = worst(d)
    scale = 1.0 / gov.ratio
    return (f"the plan predicts the {first['limit']} limit exceeded at t={first['time_s']:.2f} s "
            f"(peak {gov.name} {gov.ratio:.2f}× its capacity); safe scale "
            f"{'≈ ' if nonlinear else ''}{scale:.3f} (PGA {scale * pga:.4g} g); running anyway")


def plan(lab: str, motion: Any = None, pga_g: Optional[float] = None,
         time_scale: Optional[float] = None, duration: Optional[float] = None,
         overrides: Optional[Mapping[str, Any]] = None, compensator: Any = None,
         seed: Optional[int] = None, stability: bool = True, stability_samples: int = 20,
         keep_histories: bool = False) -> dict:
    """The plan of one test: demands, the governing limit, the largest safe scale and PGA.

    Parameters
    ----------
    lab : str
        Preset id.
    motion : str or Motion, optional
        Motion spec or Motion; default: the preset's.
    pga_g : float, optional
        PGA the test applies, g.
    time_scale : float, optional
        Time scale the test applies.
    duration : float, optional
        Plan only the first ``duration`` seconds.
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    compensator : str, optional
        For the stability margin (default: the preset's).
    seed : int, optional
        Seed of the motion (synthetic) and of the stability prediction.
    stability : bool
        Include the stability margin where the lab has a prediction.
    stability_samples : int
        Monte Carlo draws of the stability prediction.
    keep_histories : bool
        Add ``_histories`` (time and ratio histories at the requested level)
        for the plot.

    Returns
    -------
    dict
        ``lab``, ``motion`` (name, applied ``pga_g``, ``duration_s``),
        ``demands`` ``{limit: [peak demand, capacity]}`` at the requested
        level, ``units``, ``ratios``, ``peak_time_s``, ``governing`` (at the
        largest safe scale), ``max_safe_scale``, ``max_safe_pga_g``,
        ``demands_at_max_safe_scale``, ``first_exceedance`` (limit and time at
        the requested level, or None), ``search`` (method, reference runs),
        ``stability`` (margin, or None with a note), ``cost_s``.
    """
    import time
    t0 = time.perf_counter()
    preset, p, dt, mot, ground, pga = _setup(lab, motion, pga_g, time_scale, duration,
                                             overrides, seed)
    predict, nonlinear = preset.kind.plan_demands(p, ground, dt)
    at_one = predict(1.0)
    t_one = time.perf_counter() - t0
    scale, at_safe, runs = max_safe_scale(predict, at_one, nonlinear)
    stab = None
    stab_note = None
    if stability:
        from vlab.labs import LabKind
        from vlab.planning import stability_lab
        if preset.kind.offers(LabKind.stability):
            s = stability_lab(preset, overrides, compensator, seed, stability_samples)
            stab = {"stable": bool(s["stable"]), "margin_ms": float(s["margin_ms"]),
                    "critical_delay_ms": float(s["critical_delay_ms"]),
                    "expected_delay_ms": float(s["expected_delay_ms"]),
                    "compensator": s.get("compensator"),
                    "stable_for_any_delay": bool(s.get("stable_for_any_delay", False)),
                    "closed_loop_check": s.get("closed_loop_check"),
                    "note": "linear partition: the margin does not depend on the scale"}
        else:
            stab_note = f"no stability prediction for {preset.id} (vlab stability)"
    governing = worst(at_safe).name if math.isfinite(scale) else worst(at_one).name
    if stab is not None and not stab["stable"]:
        scale, governing = 0.0, "stability"
    out = {
        "lab": preset.id,
        "motion": {"name": mot.name, "pga_g": pga, "duration_s": float(mot.duration)},
        "demands": {d.name: [d.peak, d.capacity] for d in at_one},
        "units": {d.name: d.unit for d in at_one},
        "ratios": {d.name: d.ratio for d in at_one},
        "peak_time_s": {d.name: float(np.argmax(d.history) * dt) for d in at_one},
        "governing": governing,
        "max_safe_scale": scale,
        "max_safe_pga_g": scale * pga,
        "demands_at_max_safe_scale": {d.name: [d.peak, d.capacity] for d in at_safe},
        "first_exceedance": _first_exceedance(at_one, dt),
        "search": {"nonlinear": nonlinear,
                   "method": ("secant steps and bisection on the nonlinear reference"
                              if nonlinear else "linear responses scaled (derived demands "
                              "re-evaluated per scale)"),
                   "reference_runs": 1 + (runs if nonlinear else 0),
                   "tolerance": SCALE_TOLERANCE,
                   "one_pass_s": round(t_one, 3)},
        "stability": stab,
        "assumptions": preset.kind.plan_assumptions,
        "cost_s": round(time.perf_counter() - t0, 3),
    }
    if stab_note:
        out["stability_note"] = stab_note
    if keep_histories:
        out["_histories"] = {"time": dt * np.arange(len(ground)),
                             **{d.name: d.history / d.capacity for d in at_one}}
    return out


# ---------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------
_SHOW = {"m": (1e3, "mm"), "m/s": (1e3, "mm/s"), "N": (1e-3, "kN"), "m³/s": (6e4, "L/min"),
         "-": (1e6, "µε")}


def format_plan(res: Mapping[str, Any]) -> str:
    """The human report of :func:`plan`: one line per limit, the governing one marked.

    Parameters
    ----------
    res : mapping
        The result of :func:`plan`.
    """
    m = res["motion"]
    lines = [f"vlab plan {res['lab']}  —  motion {m['name']}, applied PGA {m['pga_g']:.4g} g, "
             f"{m['duration_s']:.2f} s",
             f"  {'limit':<22} {'demand':>15} {'capacity':>15} {'ratio':>6}  peak at"]
    for name, (dem, cap) in res["demands"].items():
        f, unit = _SHOW.get(res["units"][name], (1.0, res["units"][name]))
        mark = "  ◀ governs" if name == res["governing"] else ""
        lines.append(f"  {name:<22} {dem * f:>9.4g} {unit:<5} {cap * f:>9.4g} {unit:<5} "
                     f"{dem / cap:>6.3f}  {res['peak_time_s'][name]:6.2f} s{mark}")
    fe = res["first_exceedance"]
    if fe:
        lines.append(f"  exceeded    {fe['limit']} first, at t={fe['time_s']:.2f} s")
    else:
        lines.append("  within every limit at the requested level")
    s = res["search"]
    lines.append(f"  max safe    scale {res['max_safe_scale']:.4g} → PGA {res['max_safe_pga_g']:.4g} g "
                 f"(governing {res['governing']}; {s['method']}, {s['reference_runs']} reference "
                 f"run{'s' if s['reference_runs'] != 1 else ''})")
    st = res.get("stability")
    if st:
        if st.get("stable_for_any_delay"):
            lines.append(f"  stability   stable for any delay (no critical delay; expected "
                         f"{st['expected_delay_ms']:.2f} ms with {st['compensator']}); {st['note']}")
        else:
            lines.append(f"  stability   {'stable' if st['stable'] else 'UNSTABLE'}: margin "
                         f"{st['margin_ms']:.2f} ms (critical {st['critical_delay_ms']:.2f} ms, "
                         f"expected {st['expected_delay_ms']:.2f} ms with {st['compensator']}); "
                         f"{st['note']}")
    elif res.get("stability_note"):
        lines.append(f"  stability   {res['stability_note']}")
    if res.get("assumptions"):
        lines.append(f"  assumes     {res['assumptions']}")
    return "\n".join(lines)


def _atomic(path: Path, write: Callable[[str], None]) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix}")
    write(str(tmp))
    os.replace(tmp, path)


def write_plan(res: Mapping[str, Any], out_dir) -> list[Path]:
    """Write ``plan.json`` and ``plan.png`` (the ratios over the record) atomically.

    Parameters
    ----------
    res : mapping
        The result of :func:`plan` with ``keep_histories=True``.
    out_dir : str or Path
        Created if missing.

    Returns
    -------
    list of Path
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {k: v for k, v in res.items() if not k.startswith("_")}
    p_json = out / "plan.json"

    def dump(tmp):
        with open(tmp, "w") as fh:
            strict_json.dump(doc, fh, indent=2)
    _atomic(p_json, dump)
    h = res["_histories"]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name in res["demands"]:
        bold = name == res["governing"]
        ax.plot(h["time"], h[name], lw=1.6 if bold else 0.7, zorder=3 if bold else 2,
                label=name + (" (governs)" if bold else ""))
    ax.axhline(1.0, color="k", ls="--", lw=1.0, label="capacity")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("demand / capacity")
    ax.set_title(f"{res['lab']}: {res['motion']['name']} at {res['motion']['pga_g']:.3g} g "
                 f"(max safe scale {res['max_safe_scale']:.3g})")
    ax.legend(fontsize=6, ncol=3, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p_png = out / "plan.png"
    _atomic(p_png, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return [p_json, p_png]
