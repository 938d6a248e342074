"""vlab.strict_json: every JSON document vlab prints or writes is strict JSON (RFC 8259) — no
``NaN``, ``Infinity`` — checked on the real writers: ``vlab stability`` (a lab with no critical
delay: ``null`` with ``stable_for_any_delay``), ``vlab identify``, ``vlab plan`` (whose
stability margin is then unlimited), ``vlab rehearse --out`` and ``vlab sweep``."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vlab import strict_json
from vlab.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TABLE = EXAMPLES / "frame_on_table" / "frame_on_table.toml"
FRAME = EXAMPLES / "two_actuator_frame" / "two_actuator_frame.toml"


def _strict(text: str):
    """Parse ``text`` refusing NaN / Infinity (Python's json accepts them by default)."""
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def _walk(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _walk(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk(v)
    else:
        yield obj


def test_plain_maps_non_finite_numbers_to_null_and_numpy_to_python():
    doc = {"a": math.inf, "b": [np.float64("nan"), np.int64(3), np.bool_(True)],
           "c": np.array([1.0, -np.inf]), 2: (np.float32(0.5),)}
    text = strict_json.dumps(doc)
    assert _strict(text) == {"a": None, "b": [None, 3, True], "c": [1.0, None], "2": [0.5]}
    with pytest.raises(ValueError):
        _strict(json.dumps({"x": math.inf}))       # what python's json would have written


def test_stability_says_null_and_stable_for_any_delay(capsys):
    assert main(["stability", str(TABLE), "--compensator", "none", "--json"]) == 0
    doc = _strict(capsys.readouterr().out)
    assert doc["critical_delay_ms"] is None and doc["margin_ms"] is None
    assert doc["stable_for_any_delay"] is True and doc["stable"] is True
    assert "no delay destabilises" in doc["critical_delay_note"]
    assert main(["stability", str(TABLE), "--compensator", "none"]) == 0
    out = capsys.readouterr().out
    assert "inf" not in out and "unlimited (stable for any delay)" in out


@pytest.mark.slow
def test_identify_plan_report_and_sweep_are_strict(tmp_path, capsys):
    assert main(["identify", str(FRAME), "--json", "--out", str(tmp_path / "id")]) == 0
    _strict(capsys.readouterr().out)
    _strict((tmp_path / "id" / "model.json").read_text())
    assert main(["plan", str(TABLE), "--duration", "2", "--json", "--out",
                 str(tmp_path / "plan")]) == 0
    doc = _strict(capsys.readouterr().out)
    assert doc["stability"]["stable_for_any_delay"] is True
    assert doc["stability"]["margin_ms"] is None and doc["stability"]["critical_delay_ms"] is None
    assert _strict((tmp_path / "plan" / "plan.json").read_text())["stability"]["margin_ms"] is None
    assert main(["rehearse", str(FRAME), "--duration", "0.5", "--out", str(tmp_path / "run")]) == 0
    capsys.readouterr()
    rep = _strict((tmp_path / "run" / "report.json").read_text())
    assert all(not (isinstance(v, float) and not math.isfinite(v)) for v in _walk(rep))
    from vlab.sweep import run_sweep
    run_sweep(str(FRAME), {"actuator.kp": [2000.0]}, workers=1, duration=0.3,
              out_dir=tmp_path / "sweep")
    _strict((tmp_path / "sweep" / "sweep.json").read_text())
