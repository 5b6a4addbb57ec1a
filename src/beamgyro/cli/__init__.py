"""Command-line interface (typer). Thin: parse, call the library, print, write files.

Every command takes ``--device PATH`` (default: the built-in thesis device) and ``--json`` for
scripting. Invalid input prints one line ``error: ...`` and exits with status 2. Commands live in
one module per capability; importing them registers them on ``app``.
"""

from __future__ import annotations

from . import report, statics  # noqa: F401  (importing registers the commands)
from .common import app

__all__ = ["app", "main"]


def main() -> None:  # pragma: no cover
    app()
