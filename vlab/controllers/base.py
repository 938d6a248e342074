"""The compensator protocol: what sits on the command path of one loading channel.

A compensator turns the *target* that the computational side asks of a loading
channel (a displacement, a force) into the *command* given to that channel's
inner controller, every loop step. It may look at the channel's measurement.

The loop calls, for every channel and every step::

    command = compensator.step(t, target, measured)

where ``t`` is the time of the step (s), ``target`` the value wanted at the end
of the step and ``measured`` the channel's latest measurement (from the end of
the previous step), all floats in SI units of the channel (m or N).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np


@dataclass
class PlantModel:
    """What a compensator may know about the channel it compensates.

    Attributes
    ----------
    dt : float
        Loop step, s.
    tf : control.TransferFunction, vlab.identification.FrequencyResponse or None
        Continuous model from command to measurement of the channel with its
        inner control loop closed (identified, or the closed form of a
        benchmark plant), or its measured frequency response
        (:meth:`transfer_function` fits one to it).
    delay_s : float
        Equivalent delay of the channel, s (phase slope or cross-correlation).
    simulate : callable or None
        ``simulate(command: ndarray) -> measured: ndarray`` runs the bare
        loading system (no specimen feedback from the computational side) on a
        command history sampled at ``dt``; used by compensators that are
        identified on the bare loading system (feed-forward error).
    """

    dt: float
    tf: object = None
    delay_s: float = 0.0
    simulate: Optional[Callable[[np.ndarray], np.ndarray]] = field(default=None, repr=False)

    def transfer_function(self, n_poles: int = 2, fmax_hz: float = 30.0):
        """:attr:`tf` as a transfer function (None without a model).

        A measured frequency response is fitted, below ``fmax_hz``, by an
        all-pole model of ``n_poles`` poles (relative error,
        :func:`vlab.identification.fit_transfer_function`): the delay it leaves
        out stays in :attr:`delay_s`.

        Parameters
        ----------
        n_poles : int
            Poles of the fitted model.
        fmax_hz : float
            Band of the fit, Hz.
        """
        from vlab.identification import FrequencyResponse, fit_transfer_function
        if not isinstance(self.tf, FrequencyResponse):
            return self.tf
        frf = self.tf
        band = frf.freq_hz <= fmax_hz
        return fit_transfer_function(FrequencyResponse(frf.freq_hz[band], frf.H[band],
                                                       np.ones(int(band.sum()))),
                                     0, n_poles, weight="relative")


class Compensator:
    """Base class of every compensator; :meth:`step` must be cheap (no allocation).

    Subclasses set ``name`` (the ``--compensator`` value) and ``summary`` (one
    line for ``vlab describe``).
    """

    name: str = "none"
    summary: str = "no compensation: the command is the target"

    def reset(self, plant: PlantModel) -> None:
        """Prepare for a run; design from what is known of the channel.

        Parameters
        ----------
        plant : PlantModel
            The loop step ``plant.dt`` (s) and the channel's model and delay.
        """
        self.dt = plant.dt

    def step(self, t: float, target: float, measured: float) -> float:
        """Return the command for this step.

        Parameters
        ----------
        t : float
            Time at the end of the step, s.
        target : float
            What the computational side asks of the channel at ``t`` (m, m/s² or N).
        measured : float
            The channel's latest measurement (end of the previous step), same unit.

        Returns
        -------
        float
            The command for the channel's inner controller, same unit.
        """
        return target
