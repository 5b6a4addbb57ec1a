"""Command-line interface (typer). Thin: parse, call the library, print, write files.

Every command takes ``--device PATH`` (default: the built-in thesis device), ``--json`` for
scripting and ``--save PATH.nc`` for a labelled netCDF copy of the result. Invalid input prints
one line ``error: ...`` and exits with status 2. Commands live in one module per capability;
importing them registers them on ``app``. The modules are imported in the order of
:data:`~beamgyro.cli.common.PANELS` (the analysis), and each module's commands are put in its
help panel (``HELP_PANEL`` in the module, else its entry in ``PANELS``, else "More").

A process that starts here (the ``beamgyro`` script, numpy not yet imported) runs the BLAS
single-threaded (``OPENBLAS_NUM_THREADS=1`` unless set): the CLI's linear algebra is on
matrices of size 4 to 200, where the thread pools of numpy's and SciPy's two OpenBLAS copies
only cost wake-ups and spinning (the ROM build of a command took 1.5 s instead of 0.06 s on
two cores); the results are the same (each call below OpenBLAS's threading thresholds runs on
one thread anyway). Parallel kernels (numba ``prange``) do not use these pools.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys

if "numpy" not in sys.modules:  # before numpy / scipy load their OpenBLAS
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from beamgyro.cli.common import PANELS, app, panel_of_module


def _import_order(name: str) -> tuple[int, int, str]:
    for rank, mods in enumerate(PANELS.values()):
        if name in mods:
            return (rank, mods.index(name), name)
    return (len(PANELS), 0, name)


# every module of this package registers its commands on ``app`` when imported
for _mod in sorted((m.name for m in pkgutil.iter_modules(__path__) if m.name != "common"),
                   key=_import_order):
    _before = len(app.registered_commands)
    _module = importlib.import_module(f"{__name__}.{_mod}")
    _panel = getattr(_module, "HELP_PANEL", None) or panel_of_module(_mod)
    for _info in app.registered_commands[_before:]:
        if not _info.rich_help_panel:  # unset (None or typer's Default(None))
            _info.rich_help_panel = _panel

__all__ = ["app", "main"]


def main() -> None:  # pragma: no cover
    app()
