"""beamgyro: design and nonlinear dynamics of cantilever beam - rigid body MEMS gyroscopes.

The public API re-exported here is the stable surface; submodules hold the details.
"""

from .device import Device, DeviceError
from .model import NondimensionalModel, nondimensionalize
from .modes import ModeShape, ModesResult, frequency_vs_dc, natural_frequencies
from .statics import (
    PullInResult,
    StaticResult,
    contact_limit,
    pull_in,
    static_curve,
    static_deflection,
)

__version__ = "0.1.0"

_LAZY_SUBMODULES = {
    "continuation", "dynamics", "noise", "perturbation", "plots", "report", "response", "rom",
    "rotating", "shooting",
}


def __getattr__(name: str):
    """Import heavy submodules on first use: ``beamgyro.plots``, ``beamgyro.shooting``, ..."""
    if name in _LAZY_SUBMODULES:
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Device",
    "DeviceError",
    "ModeShape",
    "ModesResult",
    "NondimensionalModel",
    "PullInResult",
    "StaticResult",
    "contact_limit",
    "frequency_vs_dc",
    "natural_frequencies",
    "nondimensionalize",
    "pull_in",
    "static_curve",
    "static_deflection",
]
