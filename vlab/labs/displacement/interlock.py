"""The energy-ratio instability interlock of a displacement lab (``[parameters.interlock]``).

``interlock.energy_ratio`` (0: off), ``interlock.energy_floor`` and
``interlock.hold_s`` stop a run whose interface injects more energy than the
structure's damping dissipates (:class:`InstabilityMonitor`). One channel:
the work of its measured force on its tracking error against the
partition's dissipated energy
(:attr:`~vlab.hybrid.benchmark_partition.DisplacementInterfacePartition.energy_state`).
"""

from __future__ import annotations

import numpy as np

from vlab.jit import njit
from vlab.params import Param

__all__ = ["INTERLOCK_PARAMS", "InstabilityMonitor", "monitor_update", "monitor_within",
           "instability_monitor"]


def interlock_params(ratio: float = 0.0) -> tuple[Param, ...]:
    """The interlock's ``--set`` parameters (``ratio`` 0: off by default)."""
    return (
        Param("interlock.energy_ratio", ratio, "-", "instability interlock: stop when the energy "
              "the interface injects exceeds this multiple of the energy the damping dissipates "
              "(0: off)", minimum=0.0),
        Param("interlock.energy_floor", 0.1, "J", "instability interlock: injected energy below "
              "which it never trips", minimum=0.0),
        Param("interlock.hold_s", 0.5, "s", "instability interlock: how long the energy "
              "condition must hold", minimum=0.0),
    )


INTERLOCK_PARAMS = interlock_params()


class InstabilityMonitor:
    """Energy detector of a delay-driven instability of the hybrid loop.

    Energy balance of the hybrid structure (numerical part plus specimen):

        ΔE_mech + E_d = E_in + E_s,   E_s = ∫ F_m (ẋ_m − ẋ_d) dt,

    ``E_in`` the ground motion's input, ``E_d`` what the damping dissipates
    and ``E_s`` the energy the interface *injects*: the work of the measured
    force on the tracking error (after the energy-error monitors of Mosqueda,
    Stojadinovic & Mahin 2007). A lag τ injects ``π k_e A² sin ωτ`` per cycle
    where the damping dissipates ``π c ω A²``: for the mode that goes unstable
    first, ``E_s/E_d ≈ τ/τ_cr`` whether the response grows or decays (the
    delay is a negative damping ``≈ k_e τ``; Horiuchi's view). The monitor
    trips when ``E_s > ratio·E_d`` (and ``E_s > floor``) has held for
    ``hold_s``: with ``ratio = 1``, when the loop's negative damping outweighs
    the structure's damping. The hold skips the first cycles of a record,
    when the ratio is not yet settled (it overshoots for a fraction of a
    second even in stable tests).

    Parameters
    ----------
    ratio : float
        Multiple of the dissipated energy that ``E_s`` may reach (0: off).
    floor : float
        Energy below which it never trips, J (above what sensor noise makes).
    hold_s : float
        How long the condition must hold, s.
    partition : DisplacementInterfacePartition
        Its ``energy_dissipated`` (J) is read.
    """

    def __init__(self, ratio: float, floor: float, hold_s: float, partition):
        self.ratio = float(ratio)
        self.floor = float(floor)
        self.hold = float(hold_s)
        self.partition = partition
        # [E_s J, since s (−1: condition not holding), last x_m m, last x_d m, last F_m N]
        self._state = np.array([0.0, -1.0, 0.0, 0.0, 0.0])
        #: what :func:`monitor_update` and :func:`monitor_within` take (the partition's
        #: energies: ``energy_state[1]`` is the dissipated energy)
        self.kernel = (np.array([self.ratio, self.floor, self.hold]), self._state,
                       partition.energy_state)

    @property
    def spurious(self) -> float:
        """``E_s``, the energy the interface has injected so far, J."""
        return float(self._state[0])

    def update(self, x_d: float, x_m: float, f_m: float) -> None:
        """Add one step's work of the measured force on the tracking error.

        Parameters
        ----------
        x_d : float
            Target (desired) displacement, m.
        x_m : float
            Measured displacement, m.
        f_m : float
            Measured force, N.
        """
        monitor_update(self.kernel, float(x_d), float(x_m), float(f_m))

    def check(self, t: float):
        """The reason to stop, or None.

        Parameters
        ----------
        t : float
            Time of the step, s.
        """
        if monitor_within(self.kernel, float(t)):
            return None
        es, since = self.spurious, float(self._state[1])
        e_d = self.partition.energy_dissipated
        return (f"instability: the interface has injected more energy than "
                f"{self.ratio:g} × what the structure's damping dissipates since "
                f"t={since:.3f} s ({es:.3g} J against {e_d:.3g} J; negative net "
                f"damping: the loop's delay exceeds its critical delay) at t={t:.3f} s")


@njit
def monitor_update(monitor, x_d: float, x_m: float, f_m: float) -> None:
    """:meth:`InstabilityMonitor.update` (a kernel): the step's work of F_m on the tracking error.

    Parameters
    ----------
    monitor : tuple
        :attr:`InstabilityMonitor.kernel`.
    x_d, x_m : float
        Target and measured displacement, m.
    f_m : float
        Measured force, N.
    """
    st = monitor[1]
    st[0] += 0.5 * (f_m + st[4]) * ((x_m - st[2]) - (x_d - st[3]))
    st[2] = x_m
    st[3] = x_d
    st[4] = f_m


@njit
def monitor_within(monitor, t: float) -> bool:
    """:meth:`InstabilityMonitor.check` (a kernel): False once it trips (the hold has run out).

    Parameters
    ----------
    monitor : tuple
        :attr:`InstabilityMonitor.kernel`; the start of the condition is kept.
    t : float
        Time of the step, s.
    """
    par, st, energy = monitor
    ratio, floor, hold = par[0], par[1], par[2]
    if ratio <= 0.0:
        return True
    es = st[0]
    e_d = energy[1]
    if es > floor and es > ratio * e_d:
        if st[1] < 0.0:
            st[1] = t
        elif t - st[1] >= hold:
            return False
    else:
        st[1] = -1.0
    return True


def instability_monitor(p, partition) -> "InstabilityMonitor | None":
    """The run's monitor from ``interlock.*``; None when the partition keeps no energies.

    With ``energy_ratio = 0`` the monitor never trips but still records the
    injected energy (``interface.spurious_energy``). Several channels
    (:class:`~vlab.hybrid.multi_actuator_partition.MultiActuatorPartition`)
    have no monitor: a ratio above 0 is refused there.

    Parameters
    ----------
    p : ParamSet
    partition : object
        The run's partition: the monitor needs its ``energy_state`` (one channel).
    """
    if "interlock.energy_ratio" not in p.declared:
        return None
    if getattr(partition, "energy_state", None) is None:
        if p["interlock.energy_ratio"]:
            from vlab.errors import InputError
            raise InputError(f"interlock.energy_ratio={p['interlock.energy_ratio']:g}: the "
                             f"instability interlock watches one channel; this lab has several "
                             f"(allowed: 0, off)")
        return None
    return InstabilityMonitor(p["interlock.energy_ratio"], p["interlock.energy_floor"],
                              p["interlock.hold_s"], partition)
