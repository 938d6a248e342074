"""vlab: a virtual laboratory for real-time hybrid simulation (RTHS)."""

from vlab.errors import InputError

__all__ = ["InputError"]
__version__ = "0.1.0"
