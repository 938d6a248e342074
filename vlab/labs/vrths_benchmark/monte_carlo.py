"""The compensated loop on the benchmark's plant, and its Monte Carlo stability study."""

from __future__ import annotations

import math

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.params import ParamSet

from .parameters import DOF, shipped_lab
from .plant import PlantParameters, _plant_for_seed, draw_plant, nominal_plant, plant_tf
from .structure import numerical_structure
from .commissioning import ServoHydraulicSetup, plant_model


class _DiscretePlant:
    """A continuous model discretised with a zero-order hold, stepped with floats."""

    def __init__(self, tf, dt: float):
        import control as ct
        d = ct.c2d(ct.ss(tf), dt, method="zoh")
        self.a = np.asarray(d.A)
        self.b = np.asarray(d.B)[:, 0]
        self.c = np.asarray(d.C)[0]
        self.x = np.zeros(self.a.shape[0])
        self.y = 0.0

    def step(self, u: float) -> float:
        self.x = self.a @ self.x + self.b * u
        self.y = float(self.c @ self.x)
        return self.y


def _loop_target(dt: float, duration_s: float, seed: int) -> np.ndarray:
    """Smooth band-limited noise (0.3–12 Hz, 1 mm RMS): the target of a delay measurement."""
    from vlab.identification import band_limited_noise
    n = int(round(duration_s / dt))
    return band_limited_noise(n, dt, 12.0, rms=1e-3, f_lo=0.3, seed=seed)


def compensated_loop(p: ParamSet, pp: PlantParameters, compensator: Compensator,
                     target: np.ndarray, model: PlantModel | None = None,
                     closed_form: bool = False, lab=None) -> np.ndarray:
    """Run a compensator on the loading channel alone; return the measured history.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters
        The plant run (the set-up is built from it).
    compensator : Compensator
        Reset here on ``model``.
    target : ndarray
        Target displacement per loop step, m.
    model : PlantModel, optional
        What the compensator is designed from (default: :func:`plant_model`
        of ``pp``, or the pure delay for ``actuator.model=pure-delay``).
    closed_form : bool
        Run the benchmark's closed form ``G(s)`` of ``pp`` (zero-order hold)
        instead of the MuJoCo set-up (fast, for Monte Carlo draws).
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    ndarray
        Measured displacement at the end of each step, m.
    """
    lab = lab or shipped_lab()
    dt, _ = lab.loop_steps(p)
    n = len(target)
    pure = p["actuator.model"] == "pure-delay"
    if model is None:
        model = (PlantModel(dt=dt, tf=None, delay_s=p["actuator.delay_ms"] * 1e-3) if pure
                 else plant_model(p, pp, lab))
    compensator.reset(model)
    out = np.empty(n)
    step = compensator.step
    if pure:
        d = p["actuator.delay_ms"] * 1e-3 / dt
        cmd = np.empty(n)
        y = 0.0
        for k in range(n):
            cmd[k] = step((k + 1) * dt, float(target[k]), y)
            j = k - d
            i = int(math.floor(j))
            fr = j - i
            lo = cmd[i] if i >= 0 else 0.0
            hi = cmd[i + 1] if 0 <= i + 1 <= k else lo
            y = float(lo + fr * (hi - lo))
            out[k] = y
        return out
    if closed_form:
        plant = _DiscretePlant(plant_tf(pp), dt)
        y = 0.0
        for k in range(n):
            y = plant.step(step((k + 1) * dt, float(target[k]), y))
            out[k] = y
        return out
    setup = ServoHydraulicSetup(lab, p, pp, n, np.random.default_rng(11))
    sp = setup.specimen
    for k in range(n):
        setup.command(step((k + 1) * dt, float(target[k]), setup.x_meas))
        sp.advance()
        setup.read(k)
        out[k] = setup.x_meas
    return out


#: cheap Monte Carlo draws (critical delay, closed-form expected delay) evaluated per case
MONTE_CARLO_CHUNK = 25


def monte_carlo_case(case: tuple) -> list[tuple[float, float, float, str | None]]:
    """Evaluate Monte Carlo draws of :func:`stability`: one case of :func:`vlab.cases.run_cases`.

    Pure: the figures depend on the draws only (they are drawn, in order,
    from the seed before any case runs). A draw that cannot be evaluated is
    a row with its reason; the other draws of the case are unaffected.

    Parameters
    ----------
    case : tuple
        ``(p, compensator, draws, mode, model, lab)``: the ParamSet, the
        compensator spec, a list of :class:`PlantParameters`, and what the
        expected delay of each draw is — ``"plant"`` the phase delay of its
        closed form (uncompensated), ``"pure"`` the pure delay parameter,
        ``"time"`` a time-domain run of the compensator (designed from
        ``model``) on its closed form, ``"critical"`` not evaluated (NaN);
        and the :class:`~vlab.labs.displacement.DisplacementLab`.

    Returns
    -------
    list of tuple
        ``(critical delay s, critical frequency Hz, expected delay s, error)``
        per draw: ``error`` None, or the reason the draw failed (the figures
        are then NaN). A draw with no critical delay (``inf``: stable at any
        delay) has no critical frequency and a NaN expected delay.
    """
    from vlab.cases import _error_text
    p, compensator, draws, mode, model, lab = case
    out = []
    for d in draws:
        try:
            out.append((*_draw_figures(lab, p, compensator, d, mode, model), None))
        except Exception as exc:  # noqa: BLE001 - a failed draw is a row, not a crash
            out.append((math.nan, math.nan, math.nan, _error_text(exc)))
    return out


def _draw_figures(lab, p: ParamSet, compensator, d: PlantParameters, mode: str,
                  model) -> tuple[float, float, float]:
    """(critical delay s, critical frequency Hz, expected delay s) of one draw."""
    from vlab.identification import phase_delay
    from vlab.planning import compensator_factory, loop_delay_figures
    from vlab.stability import critical_delay_interface
    num = numerical_structure(p, lab)
    tau, fc = critical_delay_interface(num.M, num.C, num.K, DOF, (d.m_e, d.c_e, d.k_e),
                                       n_grid=4000)
    if mode == "pure":
        expected = p["actuator.delay_ms"] * 1e-3
    elif mode not in ("plant", "time") or not math.isfinite(fc):
        expected = math.nan        # not asked for, or no critical frequency to measure it at
    elif mode == "plant":
        expected = phase_delay(plant_tf(d), fc)
    else:
        dt, _ = lab.loop_steps(p)
        make = compensator_factory(lab.preset, compensator)
        tgt = _loop_target(dt, 12.0, 5)
        y = compensated_loop(p, d, make(), tgt, model, closed_form=True, lab=lab)
        expected = loop_delay_figures(tgt, y, dt, fc, skip_s=4.0)["phase_delay_at_critical_s"]
    return float(tau), float(fc), float(expected)


def stability(p: ParamSet, compensator=None, seed: int | None = None,
              n_samples: int = 200, scheduler: str | None = None, lab=None) -> dict:
    """Predicted stability of the planned test (``vlab stability vrths-benchmark``).

    Single-interface analysis (:func:`vlab.stability.critical_delay_interface`):
    the numerical part ``M_N, C_N, K_N`` meets the specimen impedance
    ``m_e s² + c_e s + k_e`` at DOF 1 through a pure delay; its critical delay
    is set against the delay the loading system is expected to have with the
    chosen compensator, *measured* on the virtual set-up: the compensator
    (designed from the identified plant) drives the actuator on a smooth
    band-limited target (0.3–12 Hz, 1 mm RMS, 16 s) and the phase delay of the
    compensated loop at the critical frequency is read from its H1 estimate
    (after the first 4 s, for adaptive compensators). With the plant's own
    closed form the margin is also checked directly: the extra pure delay the
    loop ``z·G·H`` tolerates (``delay_margin_with_plant_ms``, uncompensated).

    Monte Carlo (``n_samples`` draws of ``a3, β1, β2, k_e``, seeded): the
    critical delay of every draw; the expected delay of every draw from the
    closed form (uncompensated), or from a time-domain run of the compensator
    on the draw's closed form for the first ``min(n_samples, 10)`` draws. A
    draw that cannot be evaluated (an exception, a process that died twice)
    is a row of ``monte_carlo["failed"]`` with its reason, counted in
    ``n_failed`` and left out of the summaries; a draw with no critical
    delay (``inf``, stable at any delay) is not a failure.

    Parameters
    ----------
    p : ParamSet
    compensator : str, Compensator or None
        A name accepted by the preset (default: the preset's).
    seed : int, optional
        With a seed, the set-up is the plant drawn for ``rehearse --seed`` and
        the Monte Carlo is seeded by it; nominal plant and seed 0 otherwise.
    n_samples : int
        Monte Carlo draws (≥ 2).
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask scheduler: evaluate the draws on its
        workers (:func:`monte_carlo_case`); the figures are the same.
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    dict
        See :func:`vlab.planning.stability_lab`.
    """
    import warnings

    from vlab.identification import phase_delay
    from vlab.planning import (compensator_factory, delay_verdict, loop_delay_figures,
                               summarise_samples)
    from vlab.stability import critical_delay_interface, impedance

    lab = lab or shipped_lab()
    make = compensator_factory(lab.preset, compensator)
    comp = make()
    name = getattr(comp, "name", type(comp).__name__)
    dt, _ = lab.loop_steps(p)
    num = numerical_structure(p, lab)
    nom = nominal_plant(p, lab)
    pp = _plant_for_seed(p, seed, lab)
    pure = p["actuator.model"] == "pure-delay"

    def tau_cr(plant: PlantParameters, n_grid: int = 20000):
        return critical_delay_interface(num.M, num.C, num.K, DOF,
                                        (plant.m_e, plant.c_e, plant.k_e), n_grid=n_grid)

    tau, f_cr = tau_cr(pp)
    target = _loop_target(dt, 16.0, 3)
    measured = compensated_loop(p, pp, comp, target, lab=lab)
    fig = loop_delay_figures(target, measured, dt, f_cr, skip_s=4.0)
    out = {
        "lab": lab.preset.id,
        "analysis": "displacement partition, one interface DOF (DOF 1): critical pure delay of "
                    "M_N s² + C_N s + K_N coupled to m_e s² + c_e s + k_e "
                    "(vlab.stability.critical_delay_interface)",
        "case": int(p["case"]),
        "compensator": name,
        "actuator_model": p["actuator.model"],
        **delay_verdict(tau, f_cr, fig),
        "plant": {"sampled": pp != nom, **pp.as_dict()},
    }
    if name == "none" and not pure:
        g = plant_tf(pp)
        z = impedance(pp.m_e, pp.c_e, pp.k_e)
        from vlab.identification import _evaluate
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            extra, _ = critical_delay_interface(
                num.M, num.C, num.K, DOF, lambda s: z(s) * _evaluate(g, np.imag(s) / (2 * np.pi)))
        unstable0 = any("unstable root" in str(w.message) for w in caught)
        out["delay_margin_with_plant_ms"] = 0.0 if unstable0 else 1e3 * extra
        out["stable_with_plant_model"] = not unstable0
    # Monte Carlo under the published uncertainty: the draws here, in order, from the seed;
    # their evaluation as independent cases (vlab.cases: local processes or a Dask cluster)
    rng = np.random.default_rng([0 if seed is None else int(seed), 1])
    draws = [draw_plant(p, rng, lab) for _ in range(int(n_samples))]
    if name == "none":
        mode, m = ("pure" if pure else "plant"), len(draws)
    else:
        mode, m = "time", min(len(draws), 10)
    model = None if pure or mode != "time" else plant_model(p, pp, lab)
    cases = [(p, compensator, [d], mode, model, lab) for d in draws[:m]] if mode == "time" else []
    rest = draws[len(cases):]
    chunk = MONTE_CARLO_CHUNK
    cases += [(p, compensator, rest[i:i + chunk], "critical" if mode == "time" else mode, None,
               lab) for i in range(0, len(rest), chunk)]
    from vlab.cases import run_cases
    outcomes = run_cases(monte_carlo_case, cases, scheduler=scheduler,
                         workers=1 if scheduler is None and mode != "time" else None,
                         label="vlab-stability-draws")
    # one row per draw; a case that failed as a whole (its process died twice, a lost
    # cluster) makes each of its draws a row with that reason
    rows = []
    for case, o in zip(cases, outcomes):
        rows += o.value if o.ok else [(math.nan, math.nan, math.nan, o.error)] * len(case[2])
    failed = [{"draw": i, "reason": r[3]} for i, r in enumerate(rows) if r[3] is not None]
    ok = np.array([r[3] is None for r in rows])
    per_draw = np.array([r[:3] for r in rows], float)
    crit = per_draw[ok, :2]
    paired = ok[:m]
    exp_ = per_draw[:m, 2][paired]
    out["monte_carlo"] = {
        "n_samples": len(draws), "seed": 0 if seed is None else int(seed),
        "n_failed": len(failed),
        "failed": failed,
        "parameters": {"a3": [nom.a3, p["uncertainty.a3_std"]],
                       "b1": [nom.b1, p["uncertainty.b1_std"]],
                       "b2": [nom.b2, p["uncertainty.b2_std"]],
                       "k_e": [nom.k_e, p["uncertainty.ke_std"]]},
        "critical_delay_ms": summarise_samples(1e3 * crit[:, 0]),
        "critical_frequency_hz": summarise_samples(crit[:, 1]),
        "expected_delay_ms": summarise_samples(1e3 * exp_),
        "n_expected": int(len(exp_)),
        # a draw with an infinite critical delay (NaN expected) is stable; failed ones not counted
        "probability_unstable": (float(np.mean(exp_ >= per_draw[:m, 0][paired])) if exp_.size
                                 else None),
    }
    return out
