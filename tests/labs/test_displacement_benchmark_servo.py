"""The displacement kind's benchmark servo, pure-delay actuator and energy interlock, as a user lab file.

A lab file of ``kind = "displacement"`` (TOML + the vrths-benchmark MJCF, no
Python) that declares the vRTHS benchmark's set-up with the kind's options —
``[[channel]] servo = "benchmark"`` with the published plant, the D/A range
and bits, the LVDT and load cell, ``[parameters.interlock]`` — and the
numerical part of case 1 as matrices. Its runs must be vrths-benchmark's
(nominal plant) to 1e-9: the same plant, noise streams, integrator and
interlock, through the same kind code. The closed form of the benchmark's
``G(s)`` that the kind hands to compensators is checked against the
published expansion.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from vlab.labs import vrths_benchmark as vb
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

AREA = 8900.0 / 20.7e6


def _lab_file(tmp_path, extra: str = "") -> str:
    from vlab import mjcf
    num = vb.numerical_structure(ParamSet(vb.shipped_lab().PARAMS))
    shutil.copyfile(mjcf.asset_path("vrths-benchmark.xml"), tmp_path / "specimen.xml")

    def rows(a):
        return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in r) + "]" for r in a) + "]"
    text = f"""
[lab]
kind = "displacement"
name = "benchmark-as-a-kind"

[specimen]
file = "specimen.xml"

[[channel]]
name = "actuator"
joint = "specimen"
dof = 1
servo = "benchmark"
gain = 1.0261
a1b0 = 2.1283e13
a3 = 3.3
b1 = 425.0
b2 = 99976.0
piston_area = {AREA!r}
rated_flow = {0.5 * AREA!r}
stroke = 0.05
lvdt_noise = 1.6e-05
force_noise = 2.2
lvdt_range = 0.05
force_range = {AREA * 20.7e6!r}
{extra}
[substructure]
mass = {rows(num.M)}
damping = {rows(num.C)}
stiffness = {rows(num.K)}

[motion]
default = "synthetic:clough-penzien?duration=20&seed=1"
pga_g = 0.136

[parameters.loop]
rate_hz = 4096.0

[parameters.hydraulics]
supply_pressure = 20.7e6
bulk_modulus = 1.4e9

[parameters.sensors]
adc_bits = 18

[parameters.daq]
dac_limit_v = 3.8
dac_bits = 18

[parameters.interlock]
energy_ratio = 1.0
"""
    path = tmp_path / "lab.toml"
    path.write_text(text)
    return str(path)


COLUMNS = ("actuator.target", "actuator.command", "actuator.measured", "actuator.force_measured",
           "actuator.stroke", "actuator.velocity", "actuator.force", "interface.spurious_energy",
           *[f"{w}.floor{i}.{q}" for w in ("hybrid", "reference") for i in (1, 2, 3)
             for q in ("disp", "abs_acc")])


def _same(a, b, columns=COLUMNS):
    assert a.status == b.status and a.record.n == b.record.n
    for c in columns:
        x, y = a.record[c], b.record[c]
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * max(np.max(np.abs(y)), 1e-300),
                                   err_msg=c)


def test_the_benchmark_as_a_lab_file_runs_vrths_benchmark(tmp_path):
    """Realistic, no compensation: the kind's benchmark servo is vrths-benchmark's plant, to 1e-9."""
    lab = _lab_file(tmp_path)
    mine = rehearse(lab, seed=7, duration=1.0, compensator="none")
    ref = rehearse("vrths-benchmark", seed=7, duration=1.0, compensator="none",
                   overrides={"uncertainty.mode": "nominal"})
    assert mine.report["timing"]["compiled_steps"] == mine.record.n == 4096
    _same(mine, ref, COLUMNS + ("actuator.valve_v",))
    for q, (peak, cap) in ref.report["limits"]["actuator"].items():
        assert mine.report["limits"]["actuator"][q] == pytest.approx([peak, cap], rel=1e-9), q
    assert mine.report["tracking"] == ref.report["tracking"]


def test_the_benchmark_as_a_lab_file_ideal_and_pure_delay(tmp_path):
    lab = _lab_file(tmp_path)
    _same(rehearse(lab, seed=7, duration=0.5, ideal=True),
          rehearse("vrths-benchmark", seed=7, duration=0.5, ideal=True),
          COLUMNS[:7] + COLUMNS[8:])
    ov = {"actuator.model": "pure-delay", "actuator.delay_ms": 2.5}
    mine = rehearse(lab, seed=7, duration=0.5, compensator="none", overrides=ov)
    ref = rehearse("vrths-benchmark", seed=7, duration=0.5, compensator="none",
                   overrides={"uncertainty.mode": "nominal", **ov})
    _same(mine, ref)
    # the imposed displacement is the command 2.5 ms = 10.24 steps late (linear interpolation)
    x, c = mine.record["actuator.stroke"], mine.record["actuator.command"]
    want = c[:-11] + 0.76 * (c[1:-10] - c[:-11])
    np.testing.assert_allclose(x[11:], want, rtol=0, atol=1e-9 * np.max(np.abs(c)))
    assert np.max(np.abs(x[11:] - c[11:])) > 0.01 * np.max(np.abs(c))     # not the command


def test_the_energy_interlock_stops_the_kind_lab_like_vrths(tmp_path):
    ov = {"interlock.energy_ratio": 0.001, "interlock.hold_s": 0.01, "interlock.energy_floor": 1e-6}
    mine = rehearse(_lab_file(tmp_path), seed=1, duration=0.5, compensator="none", overrides=ov)
    ref = rehearse("vrths-benchmark", seed=1, duration=0.5, compensator="none",
                   overrides={"uncertainty.mode": "nominal", **ov})
    assert mine.status == ref.status == "aborted"
    assert mine.abort_reason == ref.abort_reason and mine.abort_reason.startswith("instability")
    _same(mine, ref)


def test_the_compensators_model_of_a_benchmark_channel_is_the_published_plant(tmp_path):
    """``G(s)`` the kind gives compensators: the vrths closed form of the nominal plant."""
    from vlab.labs import get_preset
    lab = get_preset(_lab_file(tmp_path)).kind
    p = ParamSet(lab.PARAMS)
    model = lab.channel_plant(p, lab.channels[0])
    want = vb.plant_tf(vb.nominal_plant(ParamSet(vb.shipped_lab().PARAMS)))
    np.testing.assert_allclose(model.tf.num[0][0], want.num[0][0], rtol=1e-12)
    np.testing.assert_allclose(model.tf.den[0][0], want.den[0][0], rtol=1e-9)
    # delay: the low-frequency phase slope −dφ/dω at 0 of an all-pole G
    den = want.den[0][0]
    assert model.delay_s == pytest.approx(den[-2] / den[-1], rel=1e-12)
    w = 2 * np.pi * 0.05
    g = complex(want(1j * w))
    assert -np.angle(g) / w == pytest.approx(model.delay_s, rel=1e-3)


@pytest.mark.parametrize("extra,message", [
    ('a2 = 1.0e6', r"channel.actuator.a2=1e\+06 N/m: the benchmark servo's a2 is the oil "
                   r"column's stiffness; .* k_h = 4.2297e\+06 N/m"),
    ('model = "hydraulic"', r"\[\[channel\]\] actuator model = 'hydraulic': unknown; allowed: "
                            r"servo-hydraulic, pure-delay"),
])
def test_bad_benchmark_channel_entries_are_one_line_errors(tmp_path, capsys, extra, message):
    import re

    from vlab.cli import main
    lab = _lab_file(tmp_path, extra)
    assert main(["rehearse", lab, "--duration", "0.05", "--compensator", "none"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err


def test_a_benchmark_channel_compensated_from_its_closed_form_compiled_equals_plain(tmp_path,
                                                                                  monkeypatch):
    """``model-based`` designed from the kind's ``G(s)``: every step compiled, the plain loop's run,
    and the compensation cuts the benchmark plant's ≈ 24 ms lag."""
    from tests.compiled_harness import assert_same_run, run_both
    lab = _lab_file(tmp_path)
    compiled, plain = run_both(monkeypatch, lab, seed=1, duration=1.0, compensator="model-based")
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 4096
    assert_same_run(compiled, plain)
    bare = rehearse(lab, seed=1, duration=1.0, compensator="none")
    lag = bare.report["tracking"]["actuator"]["delay_ms"]
    assert lag > 15.0
    assert abs(compiled.report["tracking"]["actuator"]["delay_ms"]) < 0.2 * lag
