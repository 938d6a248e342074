"""Declared, typed preset parameters: what ``--set KEY=VALUE`` may change.

A preset declares each tunable parameter once, with its unit and meaning;
``vlab describe`` is generated from the declaration and ``--set`` is validated
against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Optional

from vlab.errors import InputError


@dataclass(frozen=True)
class Param:
    """One tunable parameter of a preset.

    Attributes
    ----------
    key : str
        Dotted key, as used by ``--set`` (e.g. ``structure.storey_mass``).
    default : float, int, str or bool
        Default value; its type is the parameter's type.
    unit : str
        Unit of the value (``"-"`` when dimensionless).
    meaning : str
        One line for ``vlab describe``.
    choices : tuple or None
        Allowed values for a text parameter.
    minimum, maximum : float or None
        Inclusive bounds for a number.
    """

    key: str
    default: Any
    unit: str
    meaning: str
    choices: tuple | None = None
    minimum: float | None = None
    maximum: float | None = None

    @property
    def kind(self) -> type:
        """The Python type of the value."""
        return type(self.default)

    def parse(self, text: Any) -> Any:
        """Convert and check a value (text from the command line, or a Python value).

        Raises
        ------
        InputError
            When the value has the wrong type or lies outside the allowed range.
        """
        kind = self.kind
        unit = "" if self.unit == "-" else f" {self.unit}"
        if kind is bool:
            if isinstance(text, bool):
                value = text
            elif str(text).lower() in ("1", "true", "yes", "on"):
                value = True
            elif str(text).lower() in ("0", "false", "no", "off"):
                value = False
            else:
                raise InputError(f"{self.key}={text!r}: expected true or false")
        elif kind in (int, float):
            try:
                if kind is int:
                    as_float = float(text)
                    if not as_float.is_integer():
                        raise ValueError
                    value = int(as_float)
                else:
                    value = float(text)
            except (TypeError, ValueError):
                what = "a whole number" if kind is int else "a number"
                raise InputError(f"{self.key}={text!r}: expected {what}{unit and ' in' + unit}") from None
            if not math.isfinite(value):
                raise InputError(f"{self.key}={text!r}: expected a finite number")
            if self.minimum is not None and value < self.minimum or \
                    self.maximum is not None and value > self.maximum:
                lo = "-inf" if self.minimum is None else f"{self.minimum:g}"
                hi = "inf" if self.maximum is None else f"{self.maximum:g}"
                raise InputError(f"{self.key}={text!r}{unit}: allowed range is [{lo}, {hi}]{unit}")
        else:
            value = str(text)
            if self.choices is not None and value not in self.choices:
                raise InputError(f"{self.key}={text!r}: expected one of {', '.join(self.choices)}")
        return value


class ParamSet:
    """The declared parameters of a preset with their current values.

    Parameters
    ----------
    params : iterable of Param
        The declaration.
    overrides : mapping, optional
        ``{key: value}``; values may be text (from ``--set``) or Python values.
    """

    def __init__(self, params: Iterable[Param], overrides: Mapping[str, Any] | None = None):
        self.declared = {p.key: p for p in params}
        self.values = {k: p.default for k, p in self.declared.items()}
        for key, text in (overrides or {}).items():
            if key not in self.declared:
                raise InputError(f"unknown parameter {key!r}; see 'vlab describe' for the keys "
                                 f"({', '.join(sorted(self.declared)[:6])}, …)")
            self.values[key] = self.declared[key].parse(text)

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def changed(self) -> dict:
        """The values that differ from the defaults."""
        return {k: v for k, v in self.values.items() if v != self.declared[k].default}


def parse_assignments(items: Iterable[str]) -> dict[str, str]:
    """Split ``KEY=VALUE`` strings from ``--set`` into a dict.

    Raises
    ------
    InputError
        For an item without ``=``.
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. --set loop.rate_hz=2048")
        out[key.strip()] = value.strip()
    return out


#: bounds of every lab's control rate, Hz (a real RTHS controller runs at 0.1–20 kHz)
LOOP_RATE_BOUNDS_HZ = (100.0, 20000.0)


def loop_params(rate_hz: float, automatic_physics_step: str) -> tuple[Param, Param]:
    """The loop group every lab declares: ``loop.rate_hz`` and ``loop.dt_physics_s``.

    Declared here once, with one set of bounds; a lab gives its default rate
    and says what its automatic physics step is.

    Parameters
    ----------
    rate_hz : float
        The lab's default control rate, Hz.
    automatic_physics_step : str
        What ``loop.dt_physics_s = 0`` means for the lab (e.g. "control step / 5").

    Returns
    -------
    tuple of Param
    """
    lo, hi = LOOP_RATE_BOUNDS_HZ
    return (Param("loop.rate_hz", float(rate_hz), "Hz", "control (loop) rate; 1000, 1024, 2048, "
                  "4096 …", minimum=lo, maximum=hi),
            Param("loop.dt_physics_s", 0.0, "s", "MuJoCo physics step; must divide the control "
                  f"step (0: {automatic_physics_step})", minimum=0.0))


def loop_steps(p: ParamSet, substeps: int = 5,
               automatic_s: Optional[float] = None) -> tuple[float, float]:
    """Control step and physics step, s, from ``loop.rate_hz`` and ``loop.dt_physics_s``.

    Parameters
    ----------
    p : ParamSet
        A preset's values (declaring both keys).
    substeps : int
        Physics steps per control step when ``loop.dt_physics_s`` is 0 (automatic).
    automatic_s : float, optional
        The automatic physics step itself, s (e.g. a specimen file's own
        timestep), in place of control step / ``substeps``.
    """
    dt = 1.0 / p["loop.rate_hz"]
    return dt, p["loop.dt_physics_s"] or (dt / substeps if automatic_s is None else automatic_s)
