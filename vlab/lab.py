"""The Python API: a preset lab as an object you configure and rehearse.

>>> import vlab
>>> lab = vlab.load_lab("jhu-4story", {"loop.rate_hz": 2048})
>>> result = lab.rehearse(duration=5, seed=1)          # doctest: +SKIP
>>> result.tracking["force"].delay_ms                   # doctest: +SKIP

The command line is a thin layer over this module: ``vlab rehearse LAB --set
K=V …`` is ``load_lab(LAB, {K: V}).rehearse(…)``.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Optional

from vlab.labs import Preset, get_preset
from vlab.params import ParamSet
from vlab.rehearsal import Result, rehearse


class Lab:
    """A preset lab with its parameter values.

    Parameters
    ----------
    preset : Preset
        The preset, or the lab a lab file describes (see :func:`load_lab`);
        every method uses this object, never a preset looked up by its id.
    overrides : mapping, optional
        ``{dotted key: value}``, validated like ``--set`` (an unknown key or a
        value of the wrong type raises :class:`vlab.InputError`).
    """

    def __init__(self, preset: Preset, overrides: Optional[Mapping[str, Any]] = None):
        self.preset = preset
        self.params = ParamSet(preset.params, overrides)

    @property
    def id(self) -> str:
        """The preset id."""
        return self.preset.id

    @property
    def channels(self) -> tuple[str, ...]:
        """Loading channels (tables and actuators), as named in reports."""
        return self.preset.actuators

    @property
    def mimo_channels(self) -> tuple[str, ...]:
        """Channels one MIMO controller drives together (empty: one channel at a time)."""
        return self.preset.mimo_channels

    def plant_model(self):
        """The identified model of the MIMO channels, as a MIMO controller's ``reset`` gets it.

        Returns
        -------
        vlab.controllers.mimo.MimoPlantModel
        """
        from vlab.errors import InputError
        from vlab.labs import LabKind
        kind = self.preset.kind
        if not self.mimo_channels or not kind.offers(LabKind.plant_model):
            raise InputError(f"lab {self.id} drives its channels one at a time; it has no MIMO "
                             f"plant model")
        return kind.plant_model(self.params)

    def with_params(self, **overrides: Any) -> "Lab":
        """A copy with more parameters changed (keys with dots passed as ``**{"a.b": v}``)."""
        return Lab(self.preset, {**self.params.changed(), **overrides})

    def describe(self) -> dict:
        """Every declared parameter: ``{key: {"value", "unit", "meaning"}}``."""
        return {k: {"value": self.params[k], "unit": q.unit, "meaning": q.meaning}
                for k, q in self.params.declared.items()}

    def rehearse(self, motion: Any = None, *, pga_g: Optional[float] = None,
                 time_scale: Optional[float] = None, duration: Optional[float] = None,
                 compensator: Any = None, ideal: bool = False, seed: Optional[int] = None,
                 record: Optional[str] = None,
                 progress: Optional[Callable[[float], None]] = None) -> Result:
        """Run one virtual RTHS and the reference simulation.

        Parameters
        ----------
        motion : str or vlab.Motion, optional
            A motion spec (as ``--motion``) or a Motion; default: the preset's.
        pga_g : float, optional
            Scale the record to this PGA, g.
        time_scale : float, optional
            Similitude time scaling (time multiplied by this factor).
        duration : float, optional
            Simulate only the first ``duration`` seconds.
        compensator : str, object, python-control model or dict, optional
            The preset's primary channel's compensation (a name from ``vlab describe``,
            a controller with ``step(t, target, measured) -> float``, or a
            ``control.TransferFunction``/``StateSpace``), or ``{channel: …}``.
        ideal : bool
            Ideal loading system and exact sensors.
        seed : int, optional
            Seed of every random element.
        record : str, optional
            Write a rerun recording (``.rrd``) of both halves.
        progress : callable, optional
            Called with the completed fraction.

        Returns
        -------
        Result
            ``status``, ``abort_reason``, ``tracking`` (per channel: ``delay_ms``,
            ``rms_error_pct``, ``peak_error_pct``), ``accuracy``, ``report`` (the
            report.json dict) and ``histories`` (named numpy arrays).
        """
        return rehearse(self.preset, motion=motion, pga_g=pga_g, time_scale=time_scale,
                        duration=duration, overrides=self.params.changed(),
                        compensator=compensator, ideal=ideal, seed=seed, progress=progress,
                        record=record)

    def __repr__(self) -> str:
        changed = self.params.changed()
        return f"Lab({self.id!r}" + (f", {changed!r})" if changed else ")")


def load_lab(lab_id, overrides: Optional[Mapping[str, Any]] = None) -> Lab:
    """A preset lab by id (``vlab labs``) or a lab file, with parameters overridden.

    A lab file is read once, here: the Lab rehearses that file's lab (its
    specimen MJCF included) exactly as ``vlab rehearse PATH`` does.

    Parameters
    ----------
    lab_id : str, path-like or Preset
        Preset id, e.g. ``"jhu-4story"``, or a lab file (``*.toml``, e.g. one
        written by ``vlab init-lab``).
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set`` (keys from ``vlab describe``).

    Returns
    -------
    Lab
    """
    return Lab(get_preset(lab_id), overrides)
