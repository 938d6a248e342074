"""Every public name has a numpydoc docstring that documents each of its parameters."""

import inspect
import re

import vlab
import vlab.testing


def _public_callables():
    for name in vlab.__all__:
        obj = getattr(vlab, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            yield f"vlab.{name}", obj
        if inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if not meth_name.startswith("_") and inspect.isfunction(meth):
                    yield f"vlab.{name}.{meth_name}", meth
    for name in ("check_controller", "assert_tracking"):
        yield f"vlab.testing.{name}", getattr(vlab.testing, name)


def test_every_public_parameter_is_documented():
    missing = []
    for qual, obj in _public_callables():
        doc = inspect.getdoc(obj) or ""
        if not doc:
            missing.append(f"{qual}: no docstring")
            continue
        target = obj.__init__ if inspect.isclass(obj) else obj
        try:
            params = inspect.signature(target).parameters
        except (TypeError, ValueError):
            continue
        if inspect.isclass(obj):
            doc = doc + "\n" + (inspect.getdoc(obj.__init__) or "")
        for p in params.values():
            if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if not re.search(rf"^\s*{re.escape(p.name)}\b[^\n]*:", doc, re.M) and \
                    not re.search(rf"^\s*(\w+, )*{re.escape(p.name)}(, \w+)* :", doc, re.M):
                missing.append(f"{qual}: parameter {p.name!r} undocumented")
    assert not missing, "\n".join(missing)
