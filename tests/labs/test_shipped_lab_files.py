"""Every preset is a lab file: ``vlab/labs/<preset>/lab.toml`` is what ``get_preset`` reads."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest

from vlab.labfile import GENERIC_KINDS, is_generic_preset, shipped_lab_text
from vlab.labs import PRESET_IDS, code_preset, get_preset, shipped_lab_file


@pytest.mark.parametrize("lab_id", PRESET_IDS)
def test_the_shipped_lab_file_is_the_code_declaration(lab_id):
    """The shipped file states every parameter of the preset's code with its value.

    Byte equality with the text generated from the declaration: a changed default in the
    code without ``python -m vlab.labfile`` (which rewrites the files) fails here.
    """
    if is_generic_preset(lab_id):       # a lab file of a generic kind is itself the declaration
        assert code_preset(lab_id).kind.path == shipped_lab_file(lab_id)
        return
    assert shipped_lab_file(lab_id).read_text() == shipped_lab_text(code_preset(lab_id))


def test_a_preset_of_a_generic_kind_is_left_alone_by_the_rewrite(monkeypatch, tmp_path):
    """``python -m vlab.labfile`` rewrites the generated files, never a generic-kind preset's own."""
    import vlab.labs as labs
    from vlab.labfile import write_shipped_lab_files
    real = labs.shipped_lab_file
    generic = [lab_id for lab_id in PRESET_IDS if is_generic_preset(lab_id)]
    assert {"vrths-benchmark", "lehigh-3story", "lehigh-9story"} <= set(generic)
    for lab_id in PRESET_IDS:
        (tmp_path / lab_id).mkdir()
        (tmp_path / lab_id / "lab.toml").write_text(real(lab_id).read_text())
    monkeypatch.setattr(labs, "shipped_lab_file", lambda i: tmp_path / i / "lab.toml")
    written = write_shipped_lab_files()
    assert {"berkeley-insulator", "jhu-4story", "ub-3story"} <= set(generic)
    for lab_id in generic:
        assert tmp_path / lab_id / "lab.toml" not in written
    assert len(written) == len(PRESET_IDS) - len(generic)


@pytest.mark.parametrize("lab_id", PRESET_IDS)
def test_the_preset_is_read_from_its_lab_file(lab_id, tmp_path, monkeypatch):
    """A value edited in the shipped lab file is the preset's default (the file is the source).

    The edit goes to a copy of the shipped file that ``get_preset`` is pointed to, so the
    repository's file is untouched; every other parameter keeps the code's value.
    """
    import vlab.labs as labs
    text = shipped_lab_file(lab_id).read_text()
    doc = tomllib.loads(text)
    assert doc["lab"]["kind"] == lab_id or (doc["lab"]["kind"] in GENERIC_KINDS and
                                            doc["lab"]["name"] == lab_id)
    rate = doc["parameters"]["loop"]["rate_hz"]
    edited = text.replace(f"rate_hz = {rate!r}", f"rate_hz = {2 * rate!r}", 1)
    assert edited != text
    copy = tmp_path / lab_id.replace("-", "_") / "lab.toml"
    copy.parent.mkdir()
    copy.write_text(edited.replace('"../../assets/', f'"{shipped_lab_file(lab_id).parents[2]}/assets/'))
    monkeypatch.setattr(labs, "shipped_lab_file", lambda i: tmp_path / i.replace("-", "_") / "lab.toml")
    monkeypatch.setattr(labs, "_CACHE", {})
    preset = labs.get_preset(lab_id)
    values = {q.key: q.default for q in preset.params}
    code = {q.key: q.default for q in code_preset(lab_id).params}
    assert values["loop.rate_hz"] == 2 * rate
    for key, value in code.items():
        if key != "loop.rate_hz" and not key.startswith("specimen."):
            assert values[key] == value, key


@pytest.mark.parametrize("lab_id", PRESET_IDS)
def test_the_preset_names_its_shipped_specimen_files(lab_id):
    """The shipped file's ``[specimen]`` paths are the assets the code declares."""
    preset, code = get_preset(lab_id), code_preset(lab_id)
    files = dict(code.kind.specimen_files)
    assert files, "every preset has a specimen file"
    values = {q.key: q.default for q in preset.params}
    for key, name in files.items():
        assert values[key].endswith(f"/assets/{name}")
    if is_generic_preset(lab_id):       # the same file read twice: all but the kind's instance
        assert dataclasses.replace(preset, params=code.params, kind=code.kind) == code
        return
    assert dataclasses.replace(preset, params=code.params) == code


def _flat(prefix: str, value, out: dict) -> dict:
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(f"{prefix}.{k}", v, out)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _flat(f"{prefix}[{i}]", v, out)
    else:
        out[prefix] = value
    return out


@pytest.mark.slow
@pytest.mark.parametrize("lab_id", PRESET_IDS)
@pytest.mark.parametrize("ideal", [True, False], ids=["ideal", "realistic"])
def test_an_init_lab_copy_rehearses_as_the_preset(lab_id, ideal, tmp_path):
    """``vlab init-lab --from P`` + rehearse equals ``rehearse P`` (0.3 s, one seed), entry by entry.

    The copy's specimen files sit beside it, so every figure the lab computes from them (the
    commissioning designs, the references) is computed again from the copies: equal at 1e-12.
    """
    from vlab.labfile import init_lab
    from vlab.rehearsal import rehearse
    copy = str(init_lab(lab_id, tmp_path / "lab")[0])
    keys = ("status", "tracking", "accuracy", "peaks", "limits")
    want, got = ({k: rehearse(lab, duration=0.3, seed=7, ideal=ideal).report.get(k) for k in keys}
                 for lab in (lab_id, copy))
    want, got = _flat("", want, {}), _flat("", got, {})
    assert set(want) == set(got)
    for key, w in want.items():
        g = got[key]
        if isinstance(w, float):
            assert math.isclose(w, g, rel_tol=1e-12, abs_tol=1e-300) or (w != w and g != g), key
        else:
            assert w == g, key
