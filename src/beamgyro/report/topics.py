"""The report's topics: every module of :mod:`beamgyro.report` but the shared ones is a
capability's topic, exporting ``SECTIONS`` (section builders), ``ROWS`` (thesis-reproduction
row builders) and ``ORDER`` (its place in the report). Discovered here, once; the report
(:mod:`beamgyro.report`) and the reproduction table (:mod:`beamgyro.report.reproduction`) use
this registry.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from pathlib import Path

from beamgyro._core.units import short_repr
from beamgyro.device import DeviceError
from beamgyro.report.base import ReproductionRow

__all__ = ["ROW_BUILDERS", "TOPICS", "check_topics", "row_builders", "topic_names"]

_PACKAGE = __name__.rsplit(".", 1)[0]
_NOT_TOPICS = {"base", "reproduction", "topics", "values"}
# every other module here is a capability's topic: ``SECTIONS``, ``ROWS`` and ``ORDER``
TOPICS = sorted(
    (importlib.import_module(f"{_PACKAGE}.{m.name}")
     for m in pkgutil.iter_modules([str(Path(__file__).parent)])
     if m.name not in _NOT_TOPICS),
    key=lambda mod: getattr(mod, "ORDER", 100),
)

ROW_BUILDERS: list[Callable[[], list[ReproductionRow]]] = [
    b for topic in TOPICS for b in topic.ROWS
]


def topic_names() -> list[str]:
    """Names of the report's topics in report order (``reproduction`` last), e.g. "statics".

    Returns
    -------
    list of str
        The topic names.
    """
    return [t.__name__.rsplit(".", 1)[1] for t in TOPICS] + ["reproduction"]


def check_topics(topics: list[str]) -> None:
    """Raise ``DeviceError("sections = <name>: must be one of ...")`` for an unknown topic.

    Parameters
    ----------
    topics : list of str
        Topic names (:func:`topic_names`).
    """
    names = topic_names()
    for name in topics:
        if name not in names:
            raise DeviceError(f"sections = {short_repr(name)}: must be one of "
                              + ", ".join(names))


def row_builders(topics: list[str] | None = None) -> list[Callable[[], list[ReproductionRow]]]:
    """The reproduction-row builders of the named topics (all when ``None``), in table order.

    Parameters
    ----------
    topics : list of str, optional
        Topic names (:func:`topic_names`); None: all.

    Returns
    -------
    list of callable
        Builders ``() -> list[ReproductionRow]``.
    """
    if topics is None:
        return list(ROW_BUILDERS)
    check_topics(topics)
    return [b for t in TOPICS if t.__name__.rsplit(".", 1)[1] in topics for b in t.ROWS]
