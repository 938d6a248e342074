"""The package surface: load_motion dispatch, and documented public names."""

import inspect

import pytest

import vlab.motion as motion
from vlab.errors import InputError
from vlab.motion import load_motion


@pytest.mark.parametrize("spec", ["", "record.xyz", "http://example.org/x.AT2.zip", "kanai-tajimi"])
def test_unknown_forms_list_the_accepted_ones(spec):
    with pytest.raises(InputError) as ei:
        load_motion(spec)
    msg = str(ei.value)
    for form in (".AT2", ".csv", "synthetic:", "fema-p695:"):
        assert form in msg
    assert "\n" not in msg


def test_dispatch_by_suffix(tmp_path):
    (tmp_path / "a.txt").write_text("0 0\n0.01 0.1\n")
    (tmp_path / "b.CSV").write_text("t,a\n0,0\n0.02,0.1\n")
    (tmp_path / "c.at2").write_text("t\ne\nACCELERATION TIME SERIES IN UNITS OF G\n"
                                    "NPTS= 2, DT= .005 SEC\n 0.0 0.1\n")
    assert load_motion(str(tmp_path / "a.txt")).dt == pytest.approx(0.01)
    assert load_motion(str(tmp_path / "b.CSV")).dt == pytest.approx(0.02)
    assert load_motion(str(tmp_path / "c.at2")).dt == 0.005
    assert load_motion("synthetic:white-noise?duration=2", seed=1).duration == pytest.approx(2.0)


MODULES = [motion, motion.record, motion.readers, motion.spectrum, motion.synthetic, motion.fema]


def public_callables():
    """Every public function and class defined in vlab.motion, with the class members."""
    for mod in MODULES:
        for name, obj in vars(mod).items():
            if (name.startswith("_") or not callable(obj)
                    or getattr(obj, "__module__", None) != mod.__name__):
                continue
            yield name, obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if not attr.startswith("_") and (inspect.isfunction(member)
                                                     or isinstance(member, (property, classmethod))):
                        yield f"{name}.{attr}", member


@pytest.mark.parametrize("name,obj", list(public_callables()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_public_name_and_argument_is_documented(name, obj):
    target = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
    doc = inspect.getdoc(target)
    assert doc, f"{name} has no docstring"
    if isinstance(obj, property) or inspect.isclass(obj) and obj.__init__ is object.__init__:
        return
    params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
    if params:
        assert "Parameters" in doc, f"{name}: no Parameters section"
    for p in params:
        assert p in doc, f"{name}: argument {p!r} is not documented"
