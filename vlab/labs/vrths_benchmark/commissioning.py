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

from .parameters import ACTUATORS, shipped_lab
from .plant import PlantParameters, nominal_plant, run_plant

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


class ServoHydraulicSetup:
    """The benchmark's actuator with the specimen attached, driven open loop (commissioning).

    The displacement kind's loading system of the lab file's benchmark channel
    (:meth:`~vlab.labs.displacement.DisplacementLab.servo_rig`, the plant
    ``pp`` built) without a compensator: :meth:`command` runs the
    servo-controller, D/A and valve, after ``specimen.advance()`` :meth:`read`
    samples the LVDT and load cell.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    pp : PlantParameters
        The plant built (nominal or drawn).
    n_steps : int
        Steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, lab, p: ParamSet, pp: PlantParameters, n_steps: int,
                 rng: np.random.Generator):
        from vlab.controllers.base import Compensator
        from vlab.labs.displacement.loading import ControllerSet, ServoLoading
        run = run_plant(p, pp, lab)
        self.loading = ServoLoading(lab.servo_rig(lab.run_params(p, run), run), n_steps,
                                    ControllerSet(ACTUATORS, siso=[Compensator()]), rng)
        self.specimen = self.loading.specimen
        self._command = np.zeros(1)

    @property
    def x_meas(self) -> float:
        """Last LVDT reading, m."""
        return float(self.loading.x_meas[0])

    def command(self, x_c: float) -> None:
        """Servo-controller, D/A and valve for one step.

        Parameters
        ----------
        x_c : float
            Command displacement due at the end of the step, m.
        """
        self._command[0] = x_c
        self.loading.drive(0, 0.0, self._command)

    def read(self, n: int) -> None:
        """Sample the sensors at the end of a step (after ``specimen.advance()``).

        Parameters
        ----------
        n : int
            The step (0-based); the noise sample ``n + 1`` is used.
        """
        self.loading.measure(n)

    def run(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Drive the set-up open loop (no numerical substructure) by a command history.

        Parameters
        ----------
        command : ndarray, shape (n,)
            Command displacement per step, m (``n`` ≤ the ``n_steps`` given).

        Returns
        -------
        measured, force : ndarray, shape (n,)
            LVDT and load-cell readings at the end of each step, m and N.
        """
        n = len(command)
        xm = np.empty(n)
        fm = np.empty(n)
        sp, ld = self.specimen, self.loading
        for k in range(n):
            self.command(float(command[k]))
            sp.advance()
            ld.measure(k)
            xm[k] = ld.x_meas[0]
            fm[k] = ld.f_meas[0]
        return xm, fm


def _identify(lab, p: ParamSet, pp: PlantParameters, seed: int) -> IdentifiedPlant:
    from vlab import identification as ident
    dt, _ = lab.loop_steps(p)
    n = int(round(IDENTIFICATION_S / dt))
    f_hi = min(IDENTIFICATION_BAND_HZ[1], 0.45 / dt)
    r = ident.band_limited_noise(n, dt, f_hi, rms=IDENTIFICATION_RMS_M, seed=seed)
    setup = ServoHydraulicSetup(lab, p, pp, n, np.random.default_rng(seed + 1))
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
def _identify_cached(lab, items: tuple, plant: PlantParameters, seed: int) -> IdentifiedPlant:
    from vlab.cache import cached_design
    params = ParamSet(lab.PARAMS)
    params.values.update(dict(items))
    return cached_design("vrths-benchmark", (str(lab.specimen_path), items, plant, seed),
                         lambda: _identify(lab, params, plant, seed))


def identified_plant(p: ParamSet, pp: PlantParameters | None = None,
                     seed: int = 4096, lab=None) -> IdentifiedPlant:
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
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    IdentifiedPlant
    """
    lab = lab or shipped_lab()
    pp = pp or nominal_plant(p, lab)
    return _identify_cached(lab, _hardware_items(p, lab), pp, int(seed))


#: parameters that do not change the loading system (or enter it through the plant: the
#: benchmark servo's gain, a1b0, a2, a3, b1, b2 and the specimen)
_NOT_HARDWARE = ("case", "partition.", "interlock.", "uncertainty.", "actuator.model",
                 "actuator.delay_ms", "specimen.", "servo.gain", "servo.a1b0", "servo.a2",
                 "servo.a3", "servo.b1", "servo.b2")


def _hardware_items(p: ParamSet, lab) -> tuple:
    """The parameter values the set-up's identification depends on (besides the plant)."""
    plant = tuple(f"channel.{ch.name}.{k}" for ch in lab.channels
                  for k in ("gain", "a1b0", "a2", "a3", "b1", "b2"))
    return tuple(sorted((k, v) for k, v in p.values.items()
                        if not k.startswith(_NOT_HARDWARE + plant)))


def plant_model(p: ParamSet, pp: PlantParameters | None = None, lab=None) -> PlantModel:
    """What the compensator is given: the identified model, its delay, a bare-set-up simulator.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters.
    pp : PlantParameters, optional
        The plant built (default nominal).
    lab : DisplacementLab, optional
        Default: the preset's.

    Returns
    -------
    PlantModel
        ``tf`` the identified all-pole fit, ``delay_s`` the mean phase delay over
        0.5–5 Hz, ``simulate`` a run of the bare set-up on a command history.
    """
    lab = lab or shipped_lab()
    pp = pp or nominal_plant(p, lab)
    ident = identified_plant(p, pp, lab=lab)
    dt, _ = lab.loop_steps(p)
    return PlantModel(dt=dt, tf=ident.tf, delay_s=ident.delay_s,
                      simulate=_BareSetupRun(lab, p, pp))


class _BareSetupRun:
    """``PlantModel.simulate`` of the set-up: a run of the bare set-up (picklable, for workers)."""

    def __init__(self, lab, p: ParamSet, pp: PlantParameters):
        self.lab, self.p, self.pp = lab, p, pp

    def __call__(self, command: np.ndarray) -> np.ndarray:
        setup = ServoHydraulicSetup(self.lab, self.p, self.pp, len(command),
                                    np.random.default_rng(7))
        return setup.run(np.asarray(command, float))[0]
