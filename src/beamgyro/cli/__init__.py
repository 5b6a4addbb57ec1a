"""Command-line interface (typer). Thin: parse, call the library, print, write files.

Every command takes ``--device PATH`` (default: the built-in thesis device) and ``--json`` for
scripting. Invalid input prints one line ``error: ...`` and exits with status 2. Commands live in
one module per capability; importing them registers them on ``app``.
"""

from __future__ import annotations

import importlib
import pkgutil

from .common import app

# every module of this package registers its commands on ``app`` when imported
for _mod in sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name != "common"):
    importlib.import_module(f"{__name__}.{_mod}")

__all__ = ["app", "main"]


def main() -> None:  # pragma: no cover
    app()
