"""Commissioning vrths-benchmark.

Identifying the plant on the virtual set-up for the compensators.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.params import ParamSet

from .parameters import PARAMS, loop_steps
from .plant import PlantParameters, nominal_plant
from .specimen import ServoHydraulicSetup

IDENTIFICATION_S = 32.0
IDENTIFICATION_RMS_M = 5e-4
IDENTIFICATION_BAND_HZ = (0.0, 150.0)
FIT_BAND_HZ = (0.5, 100.0)
DELAY_BAND_HZ = (0.5, 5.0)


@dataclass
class IdentifiedPlant:
    """The plant as a lab identifies it on the virtual set-up.

    Attributes
    ----------
    frf : vlab.identification.FrequencyResponse
        H1 estimate, command → LVDT.
    tf : control.TransferFunction
        Rational fit (all-pole, fifth order) over :data:`FIT_BAND_HZ`.
    delay_s : float
        Mean phase delay over :data:`DELAY_BAND_HZ` (the earthquake band), s.
    equivalent_delay_s : float
        Phase-slope delay of the estimate over 0.5–10 Hz, s.
    fit_error_pct : float
        Misfit of ``tf`` against ``frf`` over the fitted band, %.
    command, measured : ndarray
        The identification record.
    dt : float
    fit_band_hz : tuple of float
        The band fitted, Hz.
    """

    frf: object
    tf: object
    delay_s: float
    equivalent_delay_s: float
    fit_error_pct: float
    command: np.ndarray
    measured: np.ndarray
    dt: float
    fit_band_hz: tuple = FIT_BAND_HZ


def _identify(p: ParamSet, pp: PlantParameters, seed: int) -> IdentifiedPlant:
    from vlab import identification as ident
    dt, _ = loop_steps(p)
    n = int(round(IDENTIFICATION_S / dt))
    f_hi = min(IDENTIFICATION_BAND_HZ[1], 0.45 / dt)
    r = ident.band_limited_noise(n, dt, f_hi, rms=IDENTIFICATION_RMS_M, seed=seed)
    setup = ServoHydraulicSetup(p, pp, n, np.random.default_rng(seed + 1))
    xm, _ = setup.run(r)
    nper = int(2 ** round(math.log2(2.0 / dt)))           # ≈ 0.5 Hz resolution
    frf = ident.h1_frf(r, xm, dt, nperseg=nper, fmax=f_hi)
    fmax = min(FIT_BAND_HZ[1], 0.9 * f_hi)
    tf = ident.fit_transfer_function(frf, 0, 5, fmin=FIT_BAND_HZ[0], fmax=fmax)
    err = ident.fit_error_pct(frf, tf, FIT_BAND_HZ[0], fmax)
    band = frf.band(*DELAY_BAND_HZ)
    delays = [ident.phase_delay(frf, f) for f in band.freq_hz]
    delay = float(np.average(delays, weights=band.coherence))
    eq = ident.equivalent_delay(frf, 0.5, 10.0)
    return IdentifiedPlant(frf, tf, delay, eq, err, r, xm, dt, (FIT_BAND_HZ[0], fmax))


@functools.lru_cache(maxsize=16)
def _identify_cached(items: tuple, plant: PlantParameters, seed: int) -> IdentifiedPlant:
    from vlab.cache import cached_design
    return cached_design("vrths-benchmark", (items, plant, seed),
                         lambda: _identify(ParamSet(PARAMS, dict(items)), plant, seed))


def identified_plant(p: ParamSet, pp: PlantParameters | None = None,
                     seed: int = 4096) -> IdentifiedPlant:
    """Identify the plant on the virtual set-up (cached per parameters and plant, also on
    disk: :mod:`vlab.cache`).

    Band-limited white noise (0–150 Hz, 0.5 mm RMS, 32 s) on the command,
    H1 estimate of command → LVDT (0.5 Hz resolution), all-pole fit of order
    five (the benchmark's structure) over 0.5–100 Hz.

    Parameters
    ----------
    p : ParamSet
    pp : PlantParameters, optional
        The plant built (default nominal).
    seed : int
        Seed of the excitation (the sensor noise uses ``seed + 1``).

    Returns
    -------
    IdentifiedPlant
    """
    pp = pp or nominal_plant(p)
    return _identify_cached(_hardware_items(p), pp, int(seed))


#: parameters that do not change the loading system (or enter it through the plant)
_NOT_HARDWARE = ("case", "substructure.", "interlock.", "uncertainty.", "actuator.model",
                 "actuator.delay_ms", "specimen.", "plant.")


def _hardware_items(p: ParamSet) -> tuple:
    """The parameter values the set-up's identification depends on (besides the plant)."""
    return tuple(sorted((k, v) for k, v in p.values.items()
                        if not k.startswith(_NOT_HARDWARE)))


def plant_model(p: ParamSet, pp: PlantParameters | None = None) -> PlantModel:
    """What the compensator is given: the identified model, its delay, a bare-set-up simulator.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    pp : PlantParameters, optional
        The plant built (default nominal).

    Returns
    -------
    PlantModel
        ``tf`` the identified all-pole fit, ``delay_s`` the mean phase delay over
        0.5–5 Hz, ``simulate`` a run of the bare set-up on a command history.
    """
    pp = pp or nominal_plant(p)
    ident = identified_plant(p, pp)
    dt, _ = loop_steps(p)
    return PlantModel(dt=dt, tf=ident.tf, delay_s=ident.delay_s,
                      simulate=_BareSetupRun(p, pp))


class _BareSetupRun:
    """``PlantModel.simulate`` of the set-up: a run of the bare set-up (picklable, for workers)."""

    def __init__(self, p: ParamSet, pp: PlantParameters):
        self.p, self.pp = p, pp

    def __call__(self, command: np.ndarray) -> np.ndarray:
        setup = ServoHydraulicSetup(self.p, self.pp, len(command), np.random.default_rng(7))
        return setup.run(np.asarray(command, float))[0]
