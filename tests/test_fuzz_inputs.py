"""Property-based tests: every reader and parser answers a result or an InputError.

Any input — random bytes, mutated valid files, random option text — gives either
a value or :class:`vlab.errors.InputError` (the CLI's one-line exit 2), never
another exception and never a hang. Example counts are kept modest so that the
suite stays within CI's time budget (each suite's ``max_examples`` below).

Not covered here: lab files and their specimen MJCF (``tests/test_fuzz_lab_files.py``) and
the server's wire input.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vlab.bounds import check_seed
from vlab.errors import InputError
from vlab.faults import KINDS, parse_fault
from vlab.motion import Motion, load_motion
from vlab.motion.readers import read_at2, read_csv
from vlab.params import Param, parse_assignments

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

VALID_AT2 = ("PEER NGA STRONG MOTION DATABASE RECORD\n"
             "Fuzz event, 1/1/2000, station, 090\n"
             "ACCELERATION TIME SERIES IN UNITS OF G\n"
             "NPTS=    7, DT=   .0100 SEC,\n"
             "  .1000000E-02  .2000000E-02 -.3000000E-02  .4000000E-02  .5000000E-02\n"
             " -.6000000E-02  .7000000E-02\n")
VALID_CSV = "time,acc\n0,0\n0.01,0.1\n0.02,-0.05\n0.03,0.0\n"


def _answers(fn, *args):
    """Call ``fn``: a value or an InputError is a pass; anything else fails the test."""
    try:
        return fn(*args)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc).strip(), repr(str(exc))
        return None


def _check_motion(m):
    if m is not None:
        assert isinstance(m, Motion)
        assert m.dt > 0 and np.all(np.isfinite(m.acc))


def _mutate(text: str, edits) -> str:
    chars = list(text)
    for pos, kind, ch in edits:
        if not chars:
            chars = [ch]
            continue
        i = pos % len(chars)
        if kind == 0:
            chars[i] = ch
        elif kind == 1:
            del chars[i]
        else:
            chars.insert(i, ch)
    return "".join(chars)


_edits = st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 2),
                            st.sampled_from(list("0123456789.-+eEDN= ,;\n\r\tx#"))), max_size=12)


@FUZZ
@given(edits=_edits)
def test_at2_reader_on_mutated_records(tmp_path_factory, edits):
    # 60 examples
    path = tmp_path_factory.mktemp("at2") / "fuzz.AT2"
    path.write_text(_mutate(VALID_AT2, edits), encoding="latin-1")
    _check_motion(_answers(read_at2, path))


@FUZZ
@given(data=st.binary(max_size=400))
def test_at2_reader_on_random_bytes(tmp_path_factory, data):
    # 60 examples
    path = tmp_path_factory.mktemp("at2") / "bytes.AT2"
    path.write_bytes(data)
    _check_motion(_answers(read_at2, path))


@FUZZ
@given(edits=_edits)
def test_csv_reader_on_mutated_records(tmp_path_factory, edits):
    # 60 examples
    path = tmp_path_factory.mktemp("csv") / "fuzz.csv"
    path.write_text(_mutate(VALID_CSV, edits), encoding="latin-1")
    _check_motion(_answers(read_csv, path))


@FUZZ
@given(rows=st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True),
                               st.floats(allow_nan=True, allow_infinity=True)), max_size=8),
       sep=st.sampled_from([",", ";", " ", "\t"]))
def test_csv_reader_on_random_numbers(tmp_path_factory, rows, sep):
    # 60 examples: NaN, inf, unordered or repeated times, huge values
    path = tmp_path_factory.mktemp("csv") / "nums.csv"
    path.write_text("".join(f"{t!r}{sep}{a!r}\n" for t, a in rows))
    _check_motion(_answers(read_csv, path))


_keys = st.sampled_from(["duration", "dt", "pga_g", "omega_g", "zeta_g", "omega_f", "zeta_f", "s0",
                         "seed", "f_low", "f_high", "rms_g", "taper", "envelope", "level",
                         "damping", "strong", "t1", "t2", "c", "bogus", ""])
_values = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e308", "-1", "0", "1e7", "1e-300",
                                     "abc", "", "none", "jennings", "high", "2", "0.5"]),
                    st.floats(-1e9, 1e9).map(repr), st.integers(-10, 10 ** 9).map(str))


def _small_enough(spec: str) -> bool:
    """Skip specs that are valid but would take long to generate (kept by the bound tests)."""
    dur, dt = 20.0, 0.005
    for part in spec.split("?", 1)[-1].split("&"):
        k, _, v = part.partition("=")
        try:
            x = float(v)
        except ValueError:
            continue
        if k == "duration":
            dur = x
        if k == "dt":
            dt = x
    return not (math.isfinite(dur) and math.isfinite(dt) and dt > 0 and dur > 0 and dur / dt > 2e5)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(name=st.sampled_from(["kanai-tajimi", "clough-penzien", "white-noise", "ieee693", "nope", ""]),
       pairs=st.lists(st.tuples(_keys, _values), max_size=4),
       junk=st.sampled_from(["", "&", "&&", "?", "=", "&=x"]))
def test_synthetic_motion_specs(name, pairs, junk):
    # 80 examples
    spec = f"synthetic:{name}?" + "&".join(f"{k}={v}" for k, v in pairs) + junk
    if not _small_enough(spec):
        return
    _check_motion(_answers(load_motion, spec, 0))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(text=st.text(max_size=40))
def test_motion_spec_free_text(text):
    # 60 examples: anything that is not a file, synthetic: or fema-p695: form
    if text.strip().lower().startswith(("synthetic:", "fema-p695:")):
        return
    _check_motion(_answers(load_motion, text, 0))


_PARAMS = [Param("loop.rate_hz", 1000.0, "Hz", "rate", minimum=100.0, maximum=20000.0),
           Param("n", 3, "-", "count", minimum=1, maximum=9),
           Param("flag", False, "-", "switch"),
           Param("mode", "a", "-", "choice", choices=("a", "b")),
           Param("free", 1.0, "m", "unbounded")]


@settings(max_examples=100, deadline=None, derandomize=True)
@given(param=st.sampled_from(_PARAMS),
       text=st.one_of(st.text(max_size=20), st.sampled_from(["nan", "inf", "-inf", "1e308", "1e309",
                                                             "-0", "1e-320", "0x10", "1_000", "9" * 400]),
                      st.floats().map(repr), st.integers(-2 ** 70, 2 ** 70).map(str)))
def test_set_values_parse_or_refuse(param, text):
    # 100 examples: every value type; inf/nan/huge refused with the range
    value = _answers(param.parse, text)
    if value is not None and param.kind in (int, float):
        assert math.isfinite(value)
        if param.minimum is not None:
            assert param.minimum <= value <= param.maximum


@settings(max_examples=60, deadline=None, derandomize=True)
@given(items=st.lists(st.text(max_size=20), max_size=4))
def test_set_assignments_split_or_refuse(items):
    # 60 examples
    out = _answers(parse_assignments, items)
    if out is not None:
        assert all(isinstance(k, str) and k for k in out)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(kind=st.one_of(st.sampled_from(KINDS), st.text(max_size=8)),
       channel=st.one_of(st.none(), st.text(max_size=10)),
       when=st.one_of(st.floats().map(repr), st.text(max_size=6)))
def test_fault_specs_parse_or_refuse(kind, channel, when):
    # 80 examples
    spec = kind + (f":{channel}" if channel is not None else "") + f"@{when}"
    f = _answers(parse_fault, spec)
    if f is not None:
        assert f.kind in KINDS and math.isfinite(f.time_s) and f.time_s >= 0


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.one_of(st.integers(-2 ** 70, 2 ** 70), st.floats(), st.text(max_size=8), st.none()))
def test_seed_valid_or_refused(seed):
    # 60 examples
    s = _answers(check_seed, seed)
    if s is not None:
        np.random.default_rng(s)
