"""pytest plugin of vlab (entry point ``pytest11``): fixtures for labs and motions.

Fixtures
--------
vlab_lab
    A :class:`vlab.Lab`; ``jhu-4story`` by default, or parametrise it over ids::

        @pytest.mark.parametrize("vlab_lab", ["jhu-4story"], indirect=True)
        def test_x(vlab_lab): ...

    A ``(id, {key: value})`` pair sets parameters too.
vlab_plant
    The identified MIMO plant model of ``vlab_lab``'s channels (default
    ``lehigh-3story``), as a MIMO controller's ``reset(plant)`` receives it:
    design a controller from it in a test, then rehearse it.
vlab_motion
    A :class:`vlab.Motion`: the preset's default motion at its default PGA, or a
    spec string given by indirect parametrisation.
"""

from __future__ import annotations

import pytest


@pytest.fixture
def vlab_lab(request):
    """A preset lab (default ``jhu-4story``); parametrise indirectly over ids."""
    from vlab import load_lab
    param = getattr(request, "param", "jhu-4story")
    if isinstance(param, tuple):
        return load_lab(param[0], param[1])
    return load_lab(param)


@pytest.fixture
def vlab_plant(request):
    """The MIMO plant model of a lab's channels (default ``lehigh-3story``); parametrise over ids."""
    from vlab import load_lab
    return load_lab(getattr(request, "param", "lehigh-3story")).plant_model()


@pytest.fixture
def vlab_motion(request):
    """A ground motion (default: jhu-4story's built-in motion at 0.2 g)."""
    from vlab import load_motion
    from vlab.labs import get_preset
    spec = getattr(request, "param", None)
    if spec is None:
        p = get_preset("jhu-4story")
        return load_motion(p.default_motion).scaled_to_pga(p.default_pga_g)
    return load_motion(spec)
