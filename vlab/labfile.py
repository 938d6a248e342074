"""Lab files: a test described in TOML, run wherever a command takes ``LAB``.

A lab file names the kind of test (a preset's, or a generic kind of
:data:`GENERIC_KINDS`, which needs no Python), its specimen file(s) — MJCF,
paths relative to the lab file — its default motion and compensation, and
the values of the kind's parameters, grouped in tables by their prefix::

    [lab]
    kind = "jhu-4story"             # a preset id, or "displacement"
    name = "my-test"                # default: the file's stem
    title = "…"

    [specimen]
    file = "jhu-4story.xml"         # the physical half (MJCF)

    [motion]
    default = "synthetic:clough-penzien?duration=20&seed=1"
    pga_g = 0.2

    [compensation]
    default = "pseudo-inverse"

    [parameters.structure]          # = --set structure.storey_mass=70 …
    storey_mass = 70.0

``vlab init-lab --from PRESET DIR`` writes one (every parameter with its
value, unit and meaning) and copies of the preset's specimen files; a preset
whose own lab file is of a generic kind (vrths-benchmark) is copied as it is.
Errors name the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import tomllib
from pathlib import Path
from typing import Any

from vlab.errors import InputError
from vlab.params import Param

#: the generic kinds: ``[lab] kind`` → ``module:function`` reading such a lab file into a Preset
GENERIC_KINDS = {
    "displacement": "vlab.labs.displacement:preset_from_lab_file",
    "shake-table": "vlab.labs.shake_table:preset_from_lab_file",
}

#: top-level tables of a lab file, and the keys each may hold
_TABLES = {"lab": {"kind", "name", "title", "source"},
           "specimen": {"file", "rig_file"},
           "motion": {"default", "pga_g"},
           "compensation": {"default"},
           "parameters": None, "substructure": None, "actuator": None, "partition": None,
           "limits": None, "outputs": None}
#: lab-file keys of [specimen] → the kind's parameter holding the path
_SPECIMEN_KEYS = {"file": "specimen.file", "rig_file": "specimen.rig_file"}


def is_lab_file(lab: Any) -> bool:
    """Whether a ``LAB`` argument is a lab file path (``*.toml``).

    Parameters
    ----------
    lab : str or Path
        The argument.
    """
    return str(lab).lower().endswith(".toml")


def _fail(path: Path, what: str) -> InputError:
    return InputError(f"lab file {str(path)!r}: {what}")


def read_toml(path: str | Path) -> dict:
    """Parse a lab file; InputError naming the file and the TOML error.

    Parameters
    ----------
    path : str or Path
        The lab file.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"lab file {str(path)!r} does not exist (a .toml lab file, or a "
                         f"preset id from 'vlab labs')")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise _fail(path, f"is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise _fail(path, "is not a text file (expected TOML)") from None


def _table(path: Path, doc: dict, name: str) -> dict:
    value = doc.get(name, {})
    if not isinstance(value, dict):
        raise _fail(path, f"{name} = {value!r}: expected a table [{name}]")
    allowed = _TABLES.get(name)
    if allowed is not None:
        for key in value:
            if key not in allowed:
                raise _fail(path, f"[{name}] {key}: unknown key; allowed: {', '.join(sorted(allowed))}")
    return value


def _string(path: Path, table: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(path, f"[{table}] {key} = {value!r}: expected a non-empty string")
    return value


def preset_defaults(path: Path, doc: dict, compensators: dict, title: str) -> dict:
    """The :class:`~vlab.labs.Preset` fields every lab kind reads alike from a lab file.

    ``[lab] name`` and ``title``, ``[motion] default`` and ``pga_g``,
    ``[compensation] default`` (one of ``compensators``), checked with one-line
    errors naming the file, table and key.

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    compensators : dict
        The compensators the lab accepts, by name.
    title : str
        The title when ``[lab] title`` is not given.

    Returns
    -------
    dict
        ``id``, ``title``, ``default_motion``, ``default_pga_g``, ``default_compensator``.
    """
    head = doc.get("lab", {})
    motion = doc.get("motion", {})
    pga = motion.get("pga_g", 0.2)
    if isinstance(pga, bool) or not isinstance(pga, (int, float)) or not pga > 0:
        raise _fail(path, f"[motion] pga_g = {pga!r}: expected a positive acceleration in g")
    comp = doc.get("compensation", {}).get("default", "none")
    if not isinstance(comp, str) or comp not in compensators:
        raise _fail(path, f"[compensation] default = {comp!r}: unknown; allowed: "
                          f"{', '.join(compensators)}")
    return {"id": _string(path, "lab", "name", head.get("name", path.stem)),
            "title": _string(path, "lab", "title", head.get("title", title)),
            "default_motion": _string(path, "motion", "default", motion.get(
                "default", "synthetic:kanai-tajimi?duration=20&seed=1")),
            "default_pga_g": float(pga), "default_compensator": comp}


def specimen_path(path: Path, key: str, value: Any) -> Path:
    """The MJCF file ``[specimen] key = value`` names (relative to the lab file ``path``).

    Parameters
    ----------
    path : Path
        The lab file.
    key : str
        The key of ``[specimen]`` (``file``, ``rig_file``).
    value : Any
        Its value.

    Raises
    ------
    InputError
        Unless ``value`` is a string naming an existing file.
    """
    text = _string(path, "specimen", key, value)
    if "\x00" in text:
        raise _fail(path, f"[specimen] {key} = {value!r}: a path cannot hold a NUL character")
    f = (path.parent / text).resolve()
    if not f.is_file():
        raise _fail(path, f"[specimen] {key} = {value!r}: no such file ({f})")
    return f


def flatten_parameters(path: Path, table: dict, prefix: str = "") -> dict[str, Any]:
    """``{dotted key: value}`` from nested ``[parameters.X]`` tables.

    Parameters
    ----------
    path : Path
        The lab file (for messages).
    table : dict
        The ``[parameters]`` table.
    prefix : str
        Dotted prefix of ``table``.
    """
    out: dict[str, Any] = {}
    for key, value in table.items():
        full = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten_parameters(path, value, full + "."))
        else:
            out[full] = value
    return out


def _parse_param(path: Path, param: Param, value: Any) -> Any:
    group, _, key = param.key.rpartition(".")
    table = f"parameters.{group}" if group else "parameters"
    if isinstance(value, (list, dict)) or (param.kind is not bool and isinstance(value, bool)):
        raise _fail(path, f"[{table}] {key} = {value!r}: expected "
                          f"{'true or false' if param.kind is bool else param.kind.__name__} "
                          f"({param.unit})")
    try:
        return param.parse(value)
    except InputError as exc:
        raise _fail(path, f"[{table}] {key}: {exc}") from None


def load_lab_file(path: str | Path):
    """The :class:`~vlab.labs.Preset` a lab file describes.

    A lab file of a preset's kind is that preset with the file's parameter
    values as its defaults, its specimen files, default motion and
    compensation.

    Parameters
    ----------
    path : str or Path
        The lab file.

    Returns
    -------
    Preset
    """
    from vlab.labs import PRESET_IDS, code_preset
    path = Path(path)
    doc = read_toml(path)
    lab = doc.get("lab", {})
    if isinstance(lab, dict) and isinstance(lab.get("kind"), str) and lab["kind"] in GENERIC_KINDS:
        import importlib
        module, function = GENERIC_KINDS[lab["kind"]].split(":")
        return getattr(importlib.import_module(module), function)(path, doc)
    kinds = ", ".join(PRESET_IDS + tuple(GENERIC_KINDS))
    unknown = [name for name in doc if name not in _TABLES]
    lab = _table(path, doc, "lab")      # the kind first: it says what else is allowed
    if "kind" not in lab:
        if unknown:                     # e.g. a misspelt [lab]
            raise _fail(path, f"[{unknown[0]}]: unknown table; allowed: {', '.join(_TABLES)} "
                              f"(and [lab] kind is missing; allowed: {kinds})")
        raise _fail(path, f"[lab] kind is missing; allowed: {kinds}")
    kind = _string(path, "lab", "kind", lab["kind"])
    if kind not in PRESET_IDS:
        raise _fail(path, f"[lab] kind = {kind!r}: unknown; allowed: {kinds}")
    if unknown:
        raise _fail(path, f"[{unknown[0]}]: unknown table; allowed: {', '.join(_TABLES)}")
    for name in ("substructure", "actuator", "partition", "limits", "outputs"):
        if name in doc:
            raise _fail(path, f"[{name}]: a {kind} lab sets these in [parameters.*] "
                              f"(see 'vlab describe {kind}')")
    base = code_preset(kind)
    values = flatten_parameters(path, _table(path, doc, "parameters"))
    declared = {q.key: q for q in base.params}
    specimen = _table(path, doc, "specimen")
    for key, value in specimen.items():
        pkey = _SPECIMEN_KEYS[key]
        if pkey not in declared:
            raise _fail(path, f"[specimen] {key}: {kind} has no such specimen file; allowed: "
                              f"{', '.join(k for k, v in _SPECIMEN_KEYS.items() if v in declared)}")
        values[pkey] = str(specimen_path(path, key, value))
    params = []
    for q in base.params:
        if q.key in values:
            value = values.pop(q.key)
            if not q.key.startswith("specimen."):  # paths were checked above
                value = _parse_param(path, q, value)
            q = dataclasses.replace(q, default=value)
        params.append(q)
    if values:
        key = sorted(values)[0]
        table, _, k = key.rpartition(".")
        raise _fail(path, f"[parameters{'.' + table if table else ''}] {k}: not a parameter of "
                          f"{kind}; see 'vlab describe {kind}' for the keys")
    motion = _table(path, doc, "motion")
    pga = motion.get("pga_g", base.default_pga_g)
    if isinstance(pga, bool) or not isinstance(pga, (int, float)) or not pga > 0:
        raise _fail(path, f"[motion] pga_g = {pga!r}: expected a positive acceleration in g")
    default_motion = _string(path, "motion", "default", motion.get("default", base.default_motion))
    comp = _table(path, doc, "compensation").get("default", base.default_compensator)
    if not isinstance(comp, str) or comp not in base.compensators:
        raise _fail(path, f"[compensation] default = {comp!r}: unknown; allowed: "
                          f"{', '.join(base.compensators)}")
    return dataclasses.replace(
        base, id=_string(path, "lab", "name", lab.get("name", path.stem)),
        title=_string(path, "lab", "title", lab.get("title", base.title)),
        source=f"lab file {path} ({kind}; {base.source})", params=tuple(params),
        default_motion=default_motion, default_pga_g=float(pga), default_compensator=comp)


def specimen_files(preset) -> dict[str, str]:
    """``{parameter key: shipped asset name}`` of the specimen files a preset uses.

    Parameters
    ----------
    preset : Preset
    """
    return dict(preset.kind.specimen_files)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(str(v), ensure_ascii=False)


def lab_file_text(preset, specimen: dict[str, str], header: list[str]) -> str:
    """The lab file of ``preset``: every parameter with its value, unit and meaning.

    Parameters
    ----------
    preset : Preset
    specimen : dict
        ``{parameter key: path written in [specimen]}`` (relative to the lab file).
    header : list of str
        Comment lines (without ``#``) after the title and source.

    Returns
    -------
    str
    """
    lines = [f"# {preset.id}: {preset.title}", f"# source: {preset.source}"]
    lines += [f"# {h}" for h in header] + [
        "", "[lab]", f"kind = {_toml_value(preset.id)}", f"name = {_toml_value(preset.id)}",
        f"title = {_toml_value(preset.title)}", "", "[specimen]"]
    inverse = {v: k for k, v in _SPECIMEN_KEYS.items()}
    for key, path in specimen.items():
        lines.append(f"{inverse[key]} = {_toml_value(path)}")
    lines += ["", "[motion]", f"default = {_toml_value(preset.default_motion)}",
              f"pga_g = {_toml_value(preset.default_pga_g)}", "", "[compensation]",
              f"default = {_toml_value(preset.default_compensator)}  # "
              f"{', '.join(preset.compensators)}"]
    groups: dict[str, list[Param]] = {}
    for q in preset.params:
        if q.key.startswith("specimen."):
            continue
        groups.setdefault(q.key.rpartition(".")[0], []).append(q)
    # ungrouped keys (e.g. vrths-benchmark's ``case``) in [parameters] itself, before its subtables
    for group, qs in sorted(groups.items(), key=lambda item: item[0] != ""):
        lines += ["", f"[parameters.{group}]" if group else "[parameters]"]
        for q in qs:
            note = f"{q.unit}; {q.meaning}" if q.unit != "-" else q.meaning
            if q.choices:
                note += f" [{'|'.join(q.choices)}]"
            lines.append(f"{q.key.rpartition('.')[2]} = {_toml_value(q.default)}  # {note}")
    return "\n".join(lines) + "\n"


#: the header of a preset's shipped lab file (``vlab/labs/<preset>/lab.toml``)
SHIPPED_HEADER = [
    "The preset as vlab ships it: 'vlab rehearse PRESET' reads this file. Copy it with",
    "'vlab init-lab --from PRESET DIR' (which puts the specimen files beside the copy) and edit",
    "the copy, not this file."]
#: the header of a lab file written by ``vlab init-lab``
INIT_HEADER = [
    "Written by 'vlab init-lab'. Rehearse it with 'vlab rehearse THIS_FILE'. The MJCF",
    "files beside it are the specimen: edit them (e.g. a joint's stiffness) and both",
    "the physical half and the reference simulation follow."]


def shipped_lab_text(preset) -> str:
    """The text of a preset's shipped lab file, from its code's declaration.

    ``tests/labs/test_shipped_lab_files.py`` checks that the shipped file is
    this text; ``python -m vlab.labfile`` rewrites the shipped files after a
    preset's declaration changed.

    Parameters
    ----------
    preset : Preset
        The preset as its code declares it (:func:`vlab.labs.code_preset`).
    """
    return lab_file_text(preset, {k: f"../../assets/{name}" for k, name in
                                  specimen_files(preset).items()}, SHIPPED_HEADER)


def is_generic_preset(preset_id: str) -> bool:
    """Whether a preset's shipped lab file is of a generic kind (:data:`GENERIC_KINDS`).

    Such a file is the preset's source, written by hand, not generated from
    code (``python -m vlab.labfile`` leaves it alone).

    Parameters
    ----------
    preset_id : str
        A preset id.
    """
    from vlab.labs import shipped_lab_file
    kind = read_toml(shipped_lab_file(preset_id)).get("lab", {}).get("kind")
    return kind in GENERIC_KINDS


def copied_lab_text(preset_id: str, specimen: dict[str, str]) -> str:
    """The text ``init-lab`` writes for a preset whose lab file is of a generic kind.

    The shipped file itself, with the ``init-lab`` header and its specimen
    files named beside the copy.

    Parameters
    ----------
    preset_id : str
        A preset id.
    specimen : dict
        ``{parameter key: shipped asset name}`` of its specimen files.
    """
    from vlab.labs import shipped_lab_file
    text = shipped_lab_file(preset_id).read_text()
    text = text.replace("\n".join(f"# {h}" for h in SHIPPED_HEADER),
                        "\n".join(f"# {h}" for h in INIT_HEADER), 1)
    for name in specimen.values():
        text = text.replace(f'"../../assets/{name}"', json.dumps(name))
    return text


def init_lab(preset_id: str, out_dir: str | Path) -> list[Path]:
    """Write ``DIR/<preset>.toml``, a copy of the preset's lab file, and its specimen files.

    Rehearsing the written file gives the preset's report.

    Parameters
    ----------
    preset_id : str
        A preset id (``vlab labs``).
    out_dir : str or Path
        The folder (created if needed; existing files are not overwritten).

    Returns
    -------
    list of Path
        The files written, the lab file first.
    """
    from vlab import mjcf
    from vlab.labs import get_preset
    if is_lab_file(preset_id):
        raise InputError(f"--from {preset_id!r}: expected a preset id (see 'vlab labs')")
    preset = get_preset(preset_id)
    out = Path(out_dir)
    files = specimen_files(preset)
    lab_path = out / f"{preset.id}.toml"
    targets = [lab_path] + [out / name for name in files.values()]
    for t in targets:
        if t.exists():
            raise InputError(f"init-lab: {str(t)!r} exists; choose an empty folder")
    out.mkdir(parents=True, exist_ok=True)
    tmp = lab_path.with_suffix(".toml.tmp")
    tmp.write_text(copied_lab_text(preset.id, files) if is_generic_preset(preset.id)
                   else lab_file_text(preset, files, INIT_HEADER))
    tmp.replace(lab_path)
    for name in files.values():
        shutil.copyfile(mjcf.asset_path(name), out / name)
    return targets


def write_shipped_lab_files() -> list[Path]:
    """Rewrite every preset's ``vlab/labs/<preset>/lab.toml`` from its code's declaration.

    A preset whose file is of a generic kind (:func:`is_generic_preset`) is skipped.

    Returns
    -------
    list of Path
        The files written.
    """
    from vlab.labs import PRESET_IDS, code_preset, shipped_lab_file
    out = []
    for lab_id in PRESET_IDS:
        if is_generic_preset(lab_id):           # the file is the preset's source
            continue
        path = shipped_lab_file(lab_id)
        path.parent.mkdir(exist_ok=True)
        path.write_text(shipped_lab_text(code_preset(lab_id)))
        out.append(path)
    return out


if __name__ == "__main__":
    for written in write_shipped_lab_files():
        print(f"wrote {written}")
