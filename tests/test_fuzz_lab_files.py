"""Property-based tests over lab files (issue 30): a mutated lab file or specimen MJCF is either
a test that runs, or one line and exit 2 — never a traceback.

Three lab files, one per way of describing a test: ``berkeley-insulator`` written by
``vlab init-lab`` (a preset's kind, two MJCF files), ``examples/two_storey_frame`` (the generic
displacement kind) and ``examples/frame_on_table`` (the generic shake-table kind). Each example
copies one, mutates it and runs ``vlab rehearse FILE`` in this process (``vlab.cli.main``,
0.02 s of a cheap motion, no compensator: nothing to identify):

* TOML: tables and keys removed, values of the wrong type (numbers, strings, booleans, lists,
  tables, dates, NaN/inf), unknown tables and keys, specimen paths that do not name an MJCF
  file. An unknown table or key, a bad path and a value of another shape (a list or table or
  date for a scalar, a scalar for a list or table) must be refused (exit 2);
* MJCF: a named joint, actuator, sensor, site or tendon removed; a numeric attribute made
  NaN, ±inf or too large for a double. A non-finite attribute must be refused (exit 2), as
  must a removed element the lab uses (every named one, for a preset's kind; one the lab file
  names, for the generic kinds).

Any other mutation may give a run (exit 0, or 3 when an interlock stops it). A refusal is one
line ``vlab: error: …``; any exception out of ``main`` fails the test. Derandomised, so every
run draws the same examples; the counts are in ``EXAMPLES``.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import json
import math
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from vlab.cli import main
from vlab.labfile import init_lab

ROOT = Path(__file__).resolve().parents[1]
#: examples per suite (each 0.01–0.4 s: the two suites take about 40 s on a busy 2-core machine)
EXAMPLES = {"toml": 200, "mjcf": 200}
SUITE = dict(deadline=datetime.timedelta(seconds=20), derandomize=True, database=None,
             suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
RUN = ["--duration", "0.02", "--compensator", "none",
       "--motion", "synthetic:kanai-tajimi?duration=1&seed=1"]


# ---------------------------------------------------------------------------
# The labs, and running one
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def labs(tmp_path_factory):
    """``{name: (folder, lab file name, specimen files, preset kind?)}``."""
    base = tmp_path_factory.mktemp("labs")
    init_lab("berkeley-insulator", base / "berkeley")
    for ex in ("two_storey_frame", "frame_on_table"):
        shutil.copytree(ROOT / "examples" / ex, base / ex)
    out = {"berkeley": (base / "berkeley", "berkeley-insulator.toml", True),
           "two_storey_frame": (base / "two_storey_frame", "two_storey_frame.toml", False),
           "frame_on_table": (base / "frame_on_table", "frame_on_table.toml", False)}
    for name, (folder, toml, _) in out.items():    # each runs as it is
        rc, err = rehearse(folder / toml)
        assert rc == 0, (name, err)
    return out


def rehearse(path: Path) -> tuple[int, str]:
    """``vlab rehearse PATH …`` in this process: (exit status, stderr without progress lines)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["rehearse", str(path), *RUN])
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()
             and not ln.lstrip().startswith("running") and not ln.startswith("vlab: warning")]
    return rc, "\n".join(lines)


def check_answer(rc: int, err: str, must_refuse: bool, what: str) -> None:
    """A run (0 or 3) or one line and exit 2; exit 2 when ``must_refuse``."""
    assert rc in (0, 2, 3), (rc, what, err)
    event(f"exit {rc}" + (" (must refuse)" if must_refuse else ""))
    if rc == 2:
        assert err.startswith("vlab: error: ") and "\n" not in err, (what, err)
        assert "Traceback" not in err
    if must_refuse:
        assert rc == 2, f"{what}: accepted (exit {rc})"


def _copy(folder: Path) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix="fuzzlab-"))
    shutil.copytree(folder, tmp / "lab")
    return tmp / "lab"


# ---------------------------------------------------------------------------
# TOML
# ---------------------------------------------------------------------------
def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):          # a TOML basic string: JSON's escapes, and DEL escaped too
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (datetime.date, datetime.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(doc: dict, prefix: str = "") -> str:
    """TOML text of a parsed document (tables as ``[a.b]``, arrays of tables inline)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            name = prefix + _key(k)
            lines += ["", f"[{name}]", dumps(v, name + ".")]
    return "\n".join(lines)


def _places(doc: dict, prefix=()) -> list[tuple]:
    """Every (table path, key) of a document, tables included."""
    out = []
    for k, v in doc.items():
        out.append((prefix, k))
        if isinstance(v, dict):
            out += _places(v, prefix + (k,))
    return out


def _table_at(doc: dict, path: tuple) -> dict:
    for k in path:
        doc = doc[k]
    return doc


def _shape(v) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, (datetime.date, datetime.time)):
        return "date"
    return type(v).__name__           # list, dict


_scalars = st.one_of(st.booleans(), st.integers(-10, 10 ** 6),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]),
                             max_size=8),
                     st.dates(), st.datetimes(), st.times())
_values = st.one_of(_scalars, st.lists(_scalars, max_size=3),
                    st.dictionaries(st.from_regex(r"[a-z_]{1,6}", fullmatch=True), _scalars,
                                    max_size=2))
_bad_paths = st.sampled_from(["missing.xml", ".", "..", "/", "/dev/null", "SELF", "", " ",
                              "no/such/dir/x.xml", "x\x00y.xml", "~/spec.xml", "*.xml"])
_mutation = st.one_of(
    st.tuples(st.just("delete"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("retype"), st.integers(0, 10 ** 6), _values),
    st.tuples(st.just("unknown"), st.integers(0, 10 ** 6),      # "zz…": never a real name
              st.from_regex(r"zz[a-z_]{0,6}", fullmatch=True), _scalars),
    st.tuples(st.just("path"), st.sampled_from(["file", "rig_file"]), _bad_paths))


def mutate_toml(doc: dict, mutations, lab_file: Path) -> tuple[dict, list[str], bool]:
    """Apply the mutations; (document, what was done, whether it must be refused).

    It must be refused when a value that cannot be right (an unknown table or key, a bad
    specimen path, a value of another shape) is still in the document at the end (a later
    mutation may have deleted it again).
    """
    wrong = []                          # (table path, key, value) put there
    done = []
    for m in mutations:
        places = _places(doc)
        if m[0] == "delete" and places:
            path, k = places[m[1] % len(places)]
            del _table_at(doc, path)[k]
            done.append(f"delete {'.'.join(path + (k,))}")
        elif m[0] == "retype" and places:
            path, k = places[m[1] % len(places)]
            old = _table_at(doc, path)[k]
            _table_at(doc, path)[k] = m[2]
            shapes = {_shape(old), _shape(m[2])}
            if len(shapes) == 2 and shapes & {"list", "dict", "date"}:
                wrong.append((path, k, m[2]))
            done.append(f"{'.'.join(path + (k,))} = {m[2]!r} (was {old!r})")
        elif m[0] == "unknown":
            tables = [()] + [p + (k,) for p, k in places if isinstance(_table_at(doc, p)[k], dict)]
            where = tables[m[1] % len(tables)]
            t = _table_at(doc, where)
            if m[2] in t:
                continue
            t[m[2]] = m[3] if where else {"x": m[3]}
            wrong.append((where, m[2], t[m[2]]))
            done.append(f"unknown {'.'.join(where + (m[2],))}")
        elif m[0] == "path":
            value = str(lab_file) if m[2] == "SELF" else m[2]
            spec = doc.get("specimen")
            if not isinstance(spec, dict) or (m[1] == "rig_file" and "rig_file" not in spec):
                continue
            spec[m[1]] = value
            wrong.append((("specimen",), m[1], value))
            done.append(f"specimen.{m[1]} = {value!r}")
    return doc, done, any(_still_there(doc, *w) for w in wrong)


def _still_there(doc: dict, path: tuple, key: str, value) -> bool:
    for k in path:
        doc = doc.get(k) if isinstance(doc, dict) else None
    return isinstance(doc, dict) and key in doc and doc[key] is value


@settings(max_examples=EXAMPLES["toml"], **SUITE)
@given(lab=st.sampled_from(["berkeley", "two_storey_frame", "frame_on_table"]),
       mutations=st.lists(_mutation, min_size=1, max_size=3))
def test_mutated_lab_files_run_or_are_refused_in_one_line(labs, lab, mutations):
    folder, name, _ = labs[lab]
    work = _copy(folder)
    try:
        path = work / name
        doc, done, refuse = mutate_toml(tomllib.loads(path.read_text()), mutations, path)
        path.write_text(dumps(doc))
        assert tomllib.loads(path.read_text()) == doc or any(
            isinstance(v, float) and math.isnan(v) for _, v in _flat(doc))   # nan != nan
        rc, err = rehearse(path)
        check_answer(rc, err, refuse, f"{lab}: {'; '.join(done)}")
    finally:
        shutil.rmtree(work.parent, ignore_errors=True)


def _flat(doc, prefix=()):
    for k, v in doc.items():
        if isinstance(v, dict):
            yield from _flat(v, prefix + (k,))
        elif isinstance(v, list):
            for x in v:
                yield prefix + (k,), x
        else:
            yield prefix + (k,), v


# ---------------------------------------------------------------------------
# MJCF
# ---------------------------------------------------------------------------
#: elements a lab may look up by name (self-closing tags only are removed)
_NAMED = ("joint", "general", "motor", "position", "velocity", "cylinder", "site", "force",
          "jointpos", "jointvel", "accelerometer", "velocimeter", "actuatorfrc", "framepos",
          "touch", "torque", "tendonpos")
_TAG = re.compile(r"<([A-Za-z_][\w.-]*)((?:[^<>\"']|\"[^\"]*\"|'[^']*')*?)(/?)>")
_ATTR = re.compile(r"([A-Za-z_][\w.:-]*)\s*=\s*\"([^\"]*)\"")
_NUMBER = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(\s+[-+]?(\d+\.?\d*|\.\d+)"
                     r"([eE][-+]?\d+)?)*\s*")
_NONFINITE = st.sampled_from(["nan", "NaN", "inf", "-inf", "+inf", "1e999", "-1e400"])


def _masked(text: str) -> str:
    """The text with its comments blanked (same length): tags are looked for outside them."""
    return re.sub(r"<!--.*?-->", lambda m: " " * len(m.group(0)), text, flags=re.S)


def removable(text: str) -> list[tuple[int, int, str]]:
    """(start, end, name) of the self-closing named elements a lab may need."""
    out = []
    for m in _TAG.finditer(_masked(text)):
        if m.group(1) in _NAMED and m.group(3) == "/":
            name = re.search(r"\bname\s*=\s*\"([^\"]*)\"", m.group(2))
            if name:
                out.append((m.start(), m.end(), name.group(1)))
    return out


def numeric_attributes(text: str) -> list[tuple[int, int, str, str, int]]:
    """(start, end, tag, attribute, number of values) of every numeric attribute's value."""
    out = []
    for m in _TAG.finditer(_masked(text)):
        base = m.start(2)
        for a in _ATTR.finditer(m.group(2)):
            if a.group(1) != "name" and _NUMBER.fullmatch(a.group(2)):
                out.append((base + a.start(2), base + a.end(2), m.group(1), a.group(1),
                            len(a.group(2).split())))
    return out


_mjcf_mutation = st.one_of(
    st.tuples(st.just("remove"), st.integers(0, 10 ** 6)),
    st.tuples(st.just("nonfinite"), st.integers(0, 10 ** 6), _NONFINITE, st.booleans()))


@settings(max_examples=EXAMPLES["mjcf"], **SUITE)
@given(lab=st.sampled_from(["berkeley", "two_storey_frame", "frame_on_table"]),
       file_index=st.integers(0, 1), mutation=_mjcf_mutation)
def test_mutated_specimen_files_run_or_are_refused_in_one_line(labs, lab, file_index, mutation):
    folder, name, preset_kind = labs[lab]
    work = _copy(folder)
    try:
        doc = tomllib.loads((work / name).read_text())
        files = [doc["specimen"][k] for k in ("file", "rig_file") if k in doc["specimen"]]
        xml = work / files[file_index % len(files)]
        text = xml.read_text()
        named_in_lab = {v for _, v in _flat(doc) if isinstance(v, str)}
        if mutation[0] == "remove":
            elements = removable(text)
            start, end, el = elements[mutation[1] % len(elements)]
            text = text[:start] + text[end:]
            refuse = preset_kind or el in named_in_lab
            what = f"{xml.name}: {el!r} removed"
        else:
            attrs = numeric_attributes(text)
            start, end, tag, attr, n = attrs[mutation[1] % len(attrs)]
            value = " ".join([mutation[2]] * n) if mutation[3] or n == 1 else \
                " ".join([mutation[2]] + text[start:end].split()[1:])
            text = text[:start] + value + text[end:]
            refuse = True
            what = f"{xml.name}: <{tag}> {attr}={value!r}"
        xml.write_text(text)
        rc, err = rehearse(work / name)
        check_answer(rc, err, refuse, f"{lab}: {what}")
    finally:
        shutil.rmtree(work.parent, ignore_errors=True)
