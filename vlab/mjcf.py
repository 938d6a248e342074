"""The specimens as MJCF files: load one, and edit it through MjSpec.

The physical half of every lab is an MJCF (MuJoCo XML) file — the shipped ones
are in ``vlab/assets/`` — and *what the file says is the specimen*. A lab's
parameters (``--set``) change the loaded model through :class:`mujoco.MjSpec`:
the lab's design function (the Python that once built the model) maps
parameter values to element attributes, and the attributes whose values differ
between the design at the default parameters and at the given ones are
written into the loaded file's elements. An attribute that no parameter
changes keeps the file's value.

Elements are matched by kind and name (unnamed ones by their parent body and
their place among its unnamed children of that kind), so that an edit of
the file also reaches the lab's *other* models of the same specimen (the
ideal loading system's model, the bare-table model …): :func:`edits` gives the
differences, :func:`apply_edits` writes them into a spec.
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path
from typing import Any, Callable

import mujoco
import numpy as np

from vlab.errors import InputError

#: the folder of the shipped specimen files
ASSET_DIR = Path(__file__).parent / "assets"

#: element kinds compared, as ``MjSpec`` list attributes
_KINDS = ("bodies", "joints", "geoms", "sites", "actuators", "tendons", "sensors", "equalities")
#: attributes that are not physics (identity, bookkeeping, drawing-only frames)
_SKIP = {"id", "name", "classname", "info", "signature", "parent", "frame", "userdata",
         "compiler", "childclass", "plugin", "default", "alt", "ialt"}
_INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
                "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "rk4": mujoco.mjtIntegrator.mjINT_RK4}


def asset_path(name: str) -> Path:
    """The shipped specimen file ``name`` (in ``vlab/assets/``).

    Parameters
    ----------
    name : str
        File name, e.g. ``"jhu-4story.xml"``.
    """
    return ASSET_DIR / name


def specimen_file(p, default_name: str, key: str = "specimen.file") -> Path:
    """The specimen file a lab's parameters name (``key``), or the shipped ``default_name``.

    Parameters
    ----------
    p : ParamSet
        The lab's parameters (``key`` may be absent or empty: the shipped file).
    default_name : str
        File name in ``vlab/assets/``.
    key : str
        The parameter holding the path.
    """
    value = p.values.get(key, "") if hasattr(p, "values") else ""
    return Path(value) if value else asset_path(default_name)


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (what a cached design of the specimen depends on).

    Parameters
    ----------
    path : str or Path
        The file.
    """
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an MjSpec; InputError naming the file when it cannot.

    Parameters
    ----------
    path : str or Path
        The MJCF file.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"specimen file {str(path)!r} does not exist (an MJCF .xml file)")
    check_finite(path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.compile()
    except Exception as exc:  # mujoco raises ValueError with the parser's message
        msg = " ".join(str(exc).split())
        raise InputError(f"specimen file {str(path)!r} is not a valid MJCF model: {msg}") from None
    return spec


#: attributes that name other elements or files, not numbers ("inf" may be a name)
_NAME_ATTRIBUTES = {"name", "class", "childclass", "joint", "joint1", "joint2", "jointinparent",
                    "tendon", "site", "body", "body1", "body2", "actuator", "objname", "refname",
                    "geom", "geom1", "geom2", "mesh", "material", "texture", "hfield", "file",
                    "target", "prefix", "cranksite", "slidersite", "model", "content_type",
                    "meshdir", "texturedir", "assetdir", "flex", "plugin", "instance", "key"}
_TAG = re.compile(r"<([A-Za-z_][\w.-]*)((?:[^<>\"']|\"[^\"]*\"|'[^']*')*)>")
_ATTRIBUTE = re.compile(r"([A-Za-z_][\w.:-]*)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")


def check_finite(path: str | Path) -> None:
    """Raise InputError when a numeric attribute of an MJCF file is not finite.

    MuJoCo reads ``nan`` and ``inf`` (and numbers too large for a double) in
    any numeric attribute; some it takes for "not given" (a geom's ``mass``),
    others make a model whose run fails later. A specimen file is refused
    up front instead, naming the element and the attribute.

    Parameters
    ----------
    path : str or Path
        The MJCF file (its comments are ignored).
    """
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError):
        return                                  # MuJoCo's parser reports it
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    for found in _TAG.finditer(text):
        tag, body = found.group(1), found.group(2)
        for m in _ATTRIBUTE.finditer(body):
            attr, value = m.group(1), m.group(2) if m.group(2) is not None else m.group(3)
            if attr in _NAME_ATTRIBUTES:
                continue
            for token in value.split():
                try:
                    x = float(token)
                except ValueError:
                    break                       # not a number: a keyword, a name
                if not math.isfinite(x):
                    el = re.search(r"\bname\s*=\s*[\"']([^\"']*)", body)
                    what = f"<{tag} name={el.group(1)!r}>" if el else f"<{tag}>"
                    line = text.count("\n", 0, found.start()) + 1
                    raise InputError(f"specimen file {str(path)!r}: {what} {attr}={value!r} "
                                     f"(line {line}): expected finite numbers")


def require_names(spec: mujoco.MjSpec, design: mujoco.MjSpec, source: str) -> None:
    """Raise InputError unless ``spec`` has every named joint, tendon, actuator, sensor and site
    of the lab's ``design`` (the elements a lab's code looks up by name).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The loaded specimen file.
    design : mujoco.MjSpec
        The lab's own model of the same specimen.
    source : str
        The file, for the message.
    """
    for kind in ("joints", "tendons", "actuators", "sensors", "sites"):
        have = {el.name for el in getattr(spec, kind) if el.name}
        for el in getattr(design, kind):
            if el.name and el.name not in have:
                raise InputError(f"specimen file {source!r} has no {kind[:-1]} named "
                                 f"{el.name!r}; the lab uses it (see the shipped file: "
                                 f"'vlab init-lab --from PRESET DIR')")


def xml_comment(text: str) -> str:
    """``text`` as XML allows it in a comment: no ``--`` (each becomes ``- -``), no trailing ``-``.

    Parameters
    ----------
    text : str
        The comment's text (between ``<!--`` and ``-->``).
    """
    text = re.sub(r"-(?=-)", "- ", text)
    return text + " " if text.endswith("-") else text


def to_xml(spec: mujoco.MjSpec) -> str:
    """``spec.to_xml()`` as well-formed XML.

    ``MjSpec.to_xml`` writes the loaded file's first comment back as it is, and
    MuJoCo's parser accepts ``--`` in a comment that XML (ElementTree, lxml,
    editors) rejects; the comment is written through :func:`xml_comment`. The
    spec itself is left as it was.

    Parameters
    ----------
    spec : mujoco.MjSpec
        A compiled spec.
    """
    comment = spec.comment
    if xml_comment(comment) == comment:
        return spec.to_xml()
    spec.comment = xml_comment(comment)
    try:
        return spec.to_xml()
    finally:
        spec.comment = comment


def _value(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.copy()
    return x


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and bool(np.array_equal(a, b))
    return a == b


def _attributes(el) -> dict[str, Any]:
    """The physical attributes of one element (numbers, arrays, enums, flags)."""
    out = {}
    for attr in dir(el):
        if attr.startswith("_") or attr in _SKIP:
            continue
        try:
            v = getattr(el, attr)
        except Exception:  # an attribute MuJoCo does not expose for this element type
            continue
        if callable(v) and not isinstance(v, (int, float)):
            continue
        if isinstance(v, (bool, int, float, np.ndarray)) or type(v).__module__.startswith("mujoco"):
            if type(v).__module__.startswith("mujoco") and not hasattr(v, "value"):
                continue  # a nested element, not an enum
            out[attr] = _value(v)
    return out


def _parent_name(el) -> str:
    try:
        parent = el.parent
    except Exception:
        return ""
    return getattr(parent, "name", "") or ""


def element_map(spec: mujoco.MjSpec) -> dict[tuple, Any]:
    """``{(kind, key): element}`` of every element of a spec.

    The key is the element's name, or ``"PARENT/#i"`` for the i-th unnamed
    element of that kind under the body ``PARENT`` (world: ``""``).

    Parameters
    ----------
    spec : mujoco.MjSpec
    """
    out: dict[tuple, Any] = {}
    for kind in _KINDS:
        unnamed: dict[str, int] = {}
        for el in getattr(spec, kind):
            if kind == "bodies" and el.name == "world":
                continue
            if el.name:
                key = el.name
            else:
                parent = _parent_name(el)
                i = unnamed.get(parent, 0)
                unnamed[parent] = i + 1
                key = f"{parent}/#{i}"
            out[(kind, key)] = el
    return out


def edits(before: mujoco.MjSpec, after: mujoco.MjSpec) -> list[tuple[tuple, str, Any]]:
    """What changes from ``before`` to ``after``: ``[((kind, key), attribute, new value)]``.

    Elements present in only one of the two are not compared (a change of the
    model's structure is not an edit).

    Parameters
    ----------
    before, after : mujoco.MjSpec
    """
    a, b = element_map(before), element_map(after)
    out = []
    for key, el_b in b.items():
        el_a = a.get(key)
        if el_a is None:
            continue
        va, vb = _attributes(el_a), _attributes(el_b)
        for attr, value in vb.items():
            if attr in va and not _same(va[attr], value):
                out.append((key, attr, value))
    return out


def apply_edits(spec: mujoco.MjSpec, changes: list[tuple[tuple, str, Any]], source: str,
                strict: bool = True) -> mujoco.MjSpec:
    """Write ``changes`` (from :func:`edits`) into the elements of ``spec``.

    Parameters
    ----------
    spec : mujoco.MjSpec
        Edited in place (and returned).
    changes : list
        ``[((kind, key), attribute, value)]``.
    source : str
        What the changes come from, for the error message.
    strict : bool
        Raise InputError when an element is missing from ``spec``; otherwise
        skip it (an edit of an element that this model of the specimen lacks,
        e.g. the table in the ideal model).
    """
    elements = element_map(spec)
    for (kind, key), attr, value in changes:
        el = elements.get((kind, key))
        if el is None:
            if strict:
                raise InputError(f"{source} changes {kind[:-1] if kind != 'bodies' else 'body'} "
                                 f"{key!r}, which the specimen file does not have")
            continue
        setattr(el, attr, value)
    return spec


def check_option(spec: mujoco.MjSpec, dt_physics: float, integrator: str, source: str) -> None:
    """Raise InputError unless the file's ``<option>`` is the physics step the lab runs.

    The loop's settings (``loop.rate_hz``, ``loop.dt_physics_s``) set the
    physics step; a file whose timestep or integrator says otherwise is
    reported rather than silently overridden.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The loaded (and edited) specimen.
    dt_physics : float
        The lab's physics step, s.
    integrator : str
        ``implicitfast``, ``euler``, ``implicit`` or ``rk4``.
    source : str
        The file, for the message.
    """
    ts = float(spec.option.timestep)
    if abs(ts - dt_physics) > 1e-9 * dt_physics:
        raise InputError(f"{source}: <option timestep={ts:g}> s differs from the lab's physics "
                         f"step {dt_physics:g} s; set --set loop.dt_physics_s={ts:g} (it must "
                         f"divide the control step) or edit the file")
    want = _INTEGRATORS[integrator]
    if spec.option.integrator != want:
        names = {v: k for k, v in _INTEGRATORS.items()}
        got = names.get(spec.option.integrator, str(spec.option.integrator))
        raise InputError(f"{source}: <option integrator={got!r}> differs from the lab's "
                         f"integrator {integrator!r}; edit the file")


def set_option(spec: mujoco.MjSpec, dt_physics: float, integrator: str) -> mujoco.MjSpec:
    """Write a physics step and integrator into ``spec.option`` (returned).

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt_physics : float
        s.
    integrator : str
        ``implicitfast``, ``euler``, ``implicit`` or ``rk4``.
    """
    spec.option.timestep = dt_physics
    spec.option.integrator = _INTEGRATORS[integrator]
    return spec


def specimen_model(design: Callable[..., mujoco.MjSpec], p, p_default, file: str | Path,
                   *, variant: tuple = (), shipped_variant: tuple = (), extra: tuple = (),
                   option: tuple[float, str] | None = None,
                   default_option: tuple[float, str] | None = None) -> mujoco.MjSpec:
    """A lab's model of its specimen: the file, edited by the parameters.

    ``variant == shipped_variant`` (the file's own model): the loaded file,
    with the attributes that the parameters ``p`` change (relative to
    ``p_default``) written into it. Another variant (e.g. the ideal loading
    system's model, which the file does not hold): the design of that variant
    at the default parameters, with the file's own edits (file relative to
    the design of the shipped variant at the defaults) and then the
    parameters' written into its elements of the same name.

    Parameters
    ----------
    design : callable
        ``design(p, *variant) -> MjSpec``: the lab's design from its parameters.
    p, p_default : ParamSet
        The parameters, and the defaults.
    file : str or Path
        The specimen file.
    variant, shipped_variant : tuple
        Extra arguments of ``design`` for the model wanted and for the file's.
    extra : tuple
        Further arguments of ``design`` with ``p`` only (e.g. a drawn plant): a
        change they make is a change by the parameters.
    option, default_option : (float, str), optional
        ``(dt_physics, integrator)`` of the lab with ``p`` and with the defaults.
        For the file's own variant: when the parameters leave the physics step
        as it is by default, the file's ``<option>`` must state it
        (:func:`check_option`); when they change it, it is written into the spec.

    Returns
    -------
    mujoco.MjSpec
    """
    source = str(file)
    loaded = load_spec(file)
    shipped = design(p_default, *shipped_variant)
    require_names(loaded, shipped, source)
    if variant == shipped_variant:
        changes = edits(shipped, design(p, *variant, *extra))
        if option is not None:
            if default_option is None or tuple(option) == tuple(default_option):
                check_option(loaded, *option, source)
            else:
                set_option(loaded, *option)
        return apply_edits(loaded, changes, f"the parameters of {source}")
    file_changes = edits(shipped, loaded)
    base = design(p_default, *variant)
    apply_edits(base, file_changes, source, strict=False)
    return apply_edits(base, edits(design(p_default, *variant), design(p, *variant, *extra)),
                       f"the parameters of {source}", strict=False)
