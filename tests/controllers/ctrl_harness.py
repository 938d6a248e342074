"""A small closed-loop harness for the compensator tests.

The plant is a discrete state space stepped once per loop step. Convention (the
loop's, vlab/controllers/base.py): at step k the compensator gets the target due
at the end of the step and the measurement from the end of step k−1, returns the
command; the command is held over the step (zero-order hold) and the plant's
output at the end of the step is the measurement of step k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from vlab.controllers.base import PlantModel
from vlab.metrics import delay_by_xcorr, rms_error_pct

# the vRTHS benchmark plant, nominal parameters (LABS.md)
BENCH = dict(gain=1.0261, a1b0=2.1283e13, a2=4.2297e6, a3=3.3, b1=425.0, b2=9.9976e4,
             me=29.13, ke=1190e3, ze=0.0097)


def benchmark_tf():
    """G(s) of the vRTHS benchmark (Maghareh, Silva & Dyke 2018) at nominal parameters."""
    p = BENCH
    s = ct.tf("s")
    ce = 2.0 * p["ze"] * math.sqrt(p["ke"] * p["me"])
    gs = p["a1b0"] / (s ** 2 + p["b1"] * s + p["b2"])
    ga = 1 / (s + p["a3"])
    gest = 1 / (p["me"] * s ** 2 + ce * s + p["ke"])
    return ct.minreal(p["gain"] * ct.feedback(gs * ct.feedback(ga * gest, p["a2"] * s), 1),
                      verbose=False)


def benchmark_split_closed_form(split_hz: float = 20.0) -> tuple[float, float, float]:
    """``(K, T, τ̂)`` of the benchmark plant, computed without vlab.

    ``K = G(0)``; ``T``: the lag of the poles slower than ``split_hz`` (the real
    pole at 48.2 rad/s, ``T = 1/48.2`` s); ``τ̂``: the rest of the plant's
    low-frequency group delay ``−dφ/dω`` at ω → 0 (read off the frequency
    response by a finite difference; its error is O(ω²), ≈ 1e-12 s here).
    """
    num, den = (np.ravel(v[0][0]) for v in ct.tfdata(benchmark_tf()))
    def h(w):
        return np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    w1, w2 = 1e-3, 2e-3
    group_delay = -(np.angle(h(w2)) - np.angle(h(w1))) / (w2 - w1)
    poles = np.roots(den)
    slow = poles[np.abs(poles) < 2 * math.pi * split_hz]
    lag = float(np.sum(-1.0 / slow.real))
    return float(np.real(h(0.0))), lag, float(group_delay - lag)


class DiscretePlant:
    """``x ← A x + B u(k − delay)``, ``y = C x``: command → measurement, one loop step at a time.

    Parameters
    ----------
    a, b, c : array_like
        Discrete state-space matrices (``b`` a column, ``c`` a row).
    delay_samples : int
        Pure transport delay on the command, steps.
    """

    def __init__(self, a, b, c, delay_samples: int = 0) -> None:
        self.a = np.atleast_2d(np.asarray(a, float))
        self.b = np.asarray(b, float).reshape(-1)
        self.c = np.asarray(c, float).reshape(-1)
        self.delay = int(delay_samples)
        self.reset()

    @classmethod
    def from_tf(cls, tf, dt: float, delay_samples: int = 0) -> "DiscretePlant":
        """Zero-order-hold discretisation of a continuous model."""
        d = ct.c2d(ct.ss(tf), dt, method="zoh")
        return cls(d.A, d.B, d.C, delay_samples)

    def reset(self) -> None:
        """Rest at zero."""
        self.x = np.zeros(self.a.shape[0])
        self.line = [0.0] * (self.delay + 1)
        self.head = 0

    def step(self, u: float) -> float:
        """Apply ``u`` over one step; return the output at its end."""
        line = self.line
        line[self.head] = u
        self.head = (self.head + 1) % len(line)
        u_del = line[self.head]
        self.x = self.a @ self.x + self.b * u_del
        return float(self.c @ self.x)

    def simulate(self, command: np.ndarray) -> np.ndarray:
        """Open loop from rest: the measurement history for a command history."""
        self.reset()
        out = np.empty(len(command))
        for k, u in enumerate(command):
            out[k] = self.step(float(u))
        self.reset()
        return out


def smooth_target(dt: float, duration_s: float = 8.0, amplitude: float = 2e-3,
                  freqs=(0.5, 0.9, 1.4, 2.1, 3.0, 3.8, 5.0), seed: int = 1) -> np.ndarray:
    """Sum of equal sines 0.5–5 Hz, random phases, 0.5 s cosine taper in, peak ``amplitude``.

    Equal amplitudes, not 1/f: with a target dominated by its lowest frequency,
    ``delay_by_xcorr`` over a few seconds is biased towards zero lag by about
    1 ms (a 1 ms delay reads 0.1 ms, see test_ctrl_performance); with this
    spectrum it reads a known delay to within 0.05 ms.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s / dt))) * dt
    f = np.asarray(freqs, float)
    ph = rng.uniform(0, 2 * np.pi, f.size)
    x = np.sin(2 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1)
    nt = int(round(0.5 / dt))
    x[:nt] *= 0.5 - 0.5 * np.cos(np.pi * np.arange(nt) / nt)
    return amplitude * x / np.max(np.abs(x))


@dataclass
class Run:
    """One closed-loop run and its figures (after the settling time ``t0``)."""

    target: np.ndarray
    command: np.ndarray
    measured: np.ndarray
    dt: float
    t0: float = 2.0

    @property
    def _sl(self) -> slice:
        return slice(int(round(self.t0 / self.dt)), None)

    @property
    def delay_ms(self) -> float:
        """Residual delay of measured behind target, ms (cross-correlation)."""
        sl = self._sl
        return 1e3 * delay_by_xcorr(self.target[sl], self.measured[sl], self.dt)

    @property
    def rms_pct(self) -> float:
        """RMS tracking error, % of the target's RMS."""
        sl = self._sl
        return rms_error_pct(self.measured[sl], self.target[sl])

    @property
    def bounded(self) -> bool:
        """Finite, and measured and command within 3× the target's peak."""
        peak = np.max(np.abs(self.target))
        return bool(np.all(np.isfinite(self.measured)) and np.all(np.isfinite(self.command))
                    and np.max(np.abs(self.measured)) < 3 * peak
                    and np.max(np.abs(self.command)) < 3 * peak)


def run_loop(comp, plant: DiscretePlant, model: PlantModel, target: np.ndarray,
             t0: float = 2.0) -> Run:
    """Close the loop: reset ``comp`` on ``model``, then step it with ``plant``."""
    comp.reset(model)
    plant.reset()
    dt = model.dt
    n = len(target)
    cmd = np.empty(n)
    meas = np.empty(n)
    y = 0.0
    step = comp.step
    pstep = plant.step
    for k in range(n):
        u = step(k * dt, float(target[k]), y)
        cmd[k] = u
        y = pstep(u)
        meas[k] = y
    return Run(target, cmd, meas, dt, t0)


def plant_model(plant: DiscretePlant, dt: float, tf, target: np.ndarray) -> PlantModel:
    """What a compensator may know: ``tf``, and the delay measured on the bare plant."""
    bare = plant.simulate(target)
    sl = slice(int(round(2.0 / dt)), None)
    delay = delay_by_xcorr(target[sl], bare[sl], dt)
    return PlantModel(dt=dt, tf=tf, delay_s=delay, simulate=plant.simulate)
