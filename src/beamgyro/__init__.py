"""beamgyro: design and nonlinear dynamics of cantilever beam - rigid body MEMS gyroscopes.

The public API re-exported here is the stable surface; submodules hold the details.
"""

__version__ = "0.1.0"

#: public names re-exported from submodules, loaded on first use: ``import beamgyro`` imports
#: neither numpy nor pydantic (so the CLI can set the process' BLAS threads first, see
#: :mod:`beamgyro.cli`), and ``beamgyro --help`` and the device commands start without
#: scipy.optimize
_LAZY_NAMES = {
    "Device": "device", "DeviceError": "device",
    "NondimensionalModel": "model", "nondimensionalize": "model",
    "ModeShape": "modes", "ModesResult": "modes", "frequency_vs_dc": "modes",
    "natural_frequencies": "modes",
    "PullInResult": "statics", "StaticResult": "statics", "contact_limit": "statics",
    "pull_in": "statics", "static_curve": "statics", "static_deflection": "statics",
}

_LAZY_SUBMODULES = {
    "codecache", "continuation", "device", "dynamics", "equilibrium", "model", "modes", "noise",
    "perturbation", "plots", "report", "response", "rom", "rotating", "shooting", "statics",
}


def __getattr__(name: str):
    """Import heavy submodules on first use: ``beamgyro.plots``, ``beamgyro.shooting``, ...,
    and the re-exported functions of ``modes`` and ``statics``."""
    import importlib

    if name in _LAZY_SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY_NAMES:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY_NAMES[name]}"), name)
        globals()[name] = value
        return value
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
