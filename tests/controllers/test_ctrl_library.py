"""The compensator registry, the protocol every compensator follows, and its documentation."""

import inspect
import re


import numpy as np
import pytest

import vlab.controllers.ats
import vlab.controllers.feedforward_error
import vlab.controllers.inverse
import vlab.controllers.library
import vlab.controllers.model_based
import vlab.controllers.polynomial
import vlab.controllers.smith
from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.library import COMPENSATORS, compensator_parameters, make_compensator
from vlab.errors import InputError

NAMES = ["none", "polynomial", "inverse", "adaptive-inverse", "ats", "model-based", "smith",
         "feedforward-error"]
MODULES = [vlab.controllers.ats, vlab.controllers.feedforward_error, vlab.controllers.inverse,
           vlab.controllers.library, vlab.controllers.model_based, vlab.controllers.polynomial,
           vlab.controllers.smith]


def test_registry_has_the_documented_names():
    assert list(COMPENSATORS) == NAMES
    assert COMPENSATORS["none"] is Compensator
    for name, cls in COMPENSATORS.items():
        assert issubclass(cls, Compensator)
        assert cls.name == name
        assert isinstance(cls.summary, str) and cls.summary and "\n" not in cls.summary


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(InputError) as err:
        make_compensator("lead-lag")
    msg = str(err.value)
    assert "'lead-lag'" in msg
    for name in NAMES:
        assert name in msg


def test_unknown_keyword_is_named_with_the_accepted_ones():
    with pytest.raises(InputError) as err:
        make_compensator("polynomial", order=2, degree=3)
    msg = str(err.value)
    assert "'degree'" in msg and "order" in msg and "delay_s" in msg
    with pytest.raises(InputError, match="accepted: none"):
        make_compensator("none", gain=2.0)


def test_make_compensator_passes_keywords():
    comp = make_compensator("ats", a1=0.03, update_every=8)
    assert comp.a1 == 0.03 and comp.update_every == 8
    assert compensator_parameters("inverse") == {"alpha": None}


@pytest.mark.parametrize("name", NAMES)
def test_every_default_compensator_runs_on_a_bare_plant_model(name):
    """reset/step work with the least a plant model may carry (dt and a delay)."""
    comp = make_compensator(name)
    comp.reset(PlantModel(dt=1e-3, delay_s=0.012))
    out = [comp.step(k * 1e-3, 1e-3 * np.sin(k * 1e-2), 0.0) for k in range(200)]
    assert all(isinstance(v, float) and np.isfinite(v) for v in out)



def _public(module):
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        yield name, obj
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and callable(member):
                    yield f"{name}.{attr}", member


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__)
def test_public_names_have_docstrings(module):
    assert module.__doc__
    for name, obj in _public(module):
        assert inspect.getdoc(obj), f"{module.__name__}.{name} has no docstring"


@pytest.mark.parametrize("name", NAMES[1:])
def test_every_constructor_parameter_is_documented(name):
    cls = COMPENSATORS[name]
    doc = inspect.getdoc(cls)
    assert "Parameters\n----------" in doc
    section = doc.split("Parameters\n----------", 1)[1]
    documented = set(re.findall(r"^(\w+) :", section, flags=re.M))
    assert set(compensator_parameters(name)) <= documented, (
        f"{name}: undocumented {set(compensator_parameters(name)) - documented}")
