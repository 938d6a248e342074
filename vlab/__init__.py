"""vlab: a virtual laboratory for real-time hybrid simulation (RTHS).

The public API:

- :func:`load_lab` → :class:`Lab` (a preset with its parameters), whose
  :meth:`Lab.rehearse` runs a test and returns a :class:`Result`;
- :func:`rehearse`, the same in one call (what ``vlab rehearse`` does);
- :func:`load_motion` and :class:`Motion` for ground motions;
- :class:`Compensator` and :class:`PlantModel`, the controller protocol (any object with
  ``step(t, target, measured) -> float`` works; see :mod:`vlab.controllers.user`);
  :class:`MimoPlantModel`, what a MIMO controller (one with ``channels``,
  ``step(t, targets, measured) -> array``) is reset with (:mod:`vlab.controllers.mimo`);
  every such controller runs inside vlab's compiled loop (called from it once per step);
- :func:`kernel` and :class:`KernelController`, a SISO controller whose step numba
  compiles, run with no Python in the step (:mod:`vlab.controllers.kernel`);
- :class:`InputError` (bad input) and :class:`ControllerError` (a user controller failed);
- :mod:`vlab.testing`, helpers and pytest fixtures for validating controllers.
"""

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.kernel import KernelController, kernel
from vlab.controllers.mimo import MimoPlantModel
from vlab.controllers.user import ControllerError
from vlab.errors import InputError
from vlab.lab import Lab, load_lab
from vlab.labs import PRESET_IDS
from vlab.motion import Motion, load_motion
from vlab.rehearsal import Result, Tracking, rehearse

__all__ = ["Compensator", "ControllerError", "InputError", "KernelController", "Lab", "MimoPlantModel",
           "Motion", "PRESET_IDS", "PlantModel", "Result", "Tracking", "kernel", "load_lab",
           "load_motion", "rehearse"]
__version__ = "0.1.0"
