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
