"""Old import paths of the flat layout, kept for one release (removed in beamgyro 0.3).

``beamgyro.model``, ``beamgyro.operating``, ... moved into the layered packages in issue 23
(docs/architecture.md). Each old module is a stub made by :func:`moved`: importing it warns
with a :class:`DeprecationWarning` naming the new home, and every attribute is looked up there
(``from beamgyro.model import groups_of`` keeps working).
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["moved"]


def moved(old: str, new: str, names: Mapping[str, str] | None = None
          ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` of the stub module ``old`` whose contents moved to ``new``.

    Parameters
    ----------
    old : str
        The old module's name (the stub's ``__name__``).
    new : str
        The module that holds its names now.
    names : mapping, optional
        Names that went to another module than ``new``: name -> module.

    Returns
    -------
    tuple
        The stub's module-level ``__getattr__`` and ``__dir__``.
    """
    names = dict(names or {})
    homes = sorted({new, *names.values()})
    warnings.warn(f"{old} moved to {' / '.join(homes)}; the old path is removed in beamgyro 0.3",
                  DeprecationWarning, stacklevel=3)

    def __getattr__(name: str) -> Any:
        module = importlib.import_module(names.get(name, new))
        try:
            return getattr(module, name)
        except AttributeError:
            raise AttributeError(f"module {old!r} has no attribute {name!r}") from None

    def __dir__() -> list[str]:
        out = set(names)
        for home in homes:
            module = importlib.import_module(home)
            public = getattr(module, "__all__", None)
            out.update(public if public is not None else
                       (n for n in vars(module) if not n.startswith("_")))
        return sorted(out)

    return __getattr__, __dir__
