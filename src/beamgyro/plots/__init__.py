"""Matplotlib figures: one function per figure kind, grouped by capability.

Each function takes result objects and returns a :class:`matplotlib.figure.Figure`. Every
submodule's public functions (its ``__all__``) are re-exported here, e.g.
``beamgyro.plots.static_deflection``.

The package leaves the matplotlib backend alone (notebooks keep theirs); the command line picks
the non-interactive Agg backend itself (:func:`beamgyro.cli.common.use_agg_backend`).
"""

from __future__ import annotations

import importlib
import pkgutil

__all__: list[str] = []
for _m in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    _mod = importlib.import_module(f"{__name__}.{_m}")
    for _name in getattr(_mod, "__all__", []):
        globals()[_name] = getattr(_mod, _name)
        __all__.append(_name)
