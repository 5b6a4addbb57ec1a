"""The result cache of expensive deterministic analyses shared between report sections.

:func:`memo` computes ``fn(*args, **kwargs)`` once per (function, canonical arguments). An
argument with a ``memo_key()`` method (:class:`~beamgyro.device.Device`, the
:class:`~beamgyro.rom.reduced.ReducedOrderModel`) is keyed by it; others by value. The cache
is bounded (LRU) and process-wide; :func:`clear` empties it (and
:func:`beamgyro.rom.build.clear` empties it with the ROM cache).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

__all__ = ["LRU", "MISSING", "clear", "memo"]

T = TypeVar("T")

_RESULT_CACHE_SIZE = 256


class LRU(OrderedDict):
    """A bounded least-recently-used mapping.

    :meth:`get_lru` returns :data:`MISSING` for an absent key; :meth:`put` evicts the least
    recently used entries beyond ``size``.

    Parameters
    ----------
    size : int
        Most entries kept.
    """

    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def get_lru(self, key: Hashable) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        return MISSING

    def put(self, key: Hashable, value: Any) -> None:
        self[key] = value
        self.move_to_end(key)
        while len(self) > self.size:
            self.popitem(last=False)


_MISSING = object()


#: what :meth:`LRU.get_lru` returns for a missing key
MISSING = object()
_RESULTS = LRU(_RESULT_CACHE_SIZE)


def clear() -> None:
    """Empty the result cache."""
    _RESULTS.clear()


def _freeze(value: Any) -> Hashable:
    """A hashable stand-in for an argument (floats by value, sequences as tuples)."""
    if isinstance(value, dict):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, float) and math.isnan(value):
        return ("nan",)
    if hasattr(value, "tolist"):
        return _freeze(value.tolist())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__, _freeze(dataclasses.asdict(value)))
    hash(value)
    return value


def memo(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, computed once per (function, canonical arguments).

    The result cache for deterministic analyses shared between report sections and rows
    (a frequency-response, a slow flow, attractors, ...). Arguments are bound to ``fn``'s
    signature with its defaults, so ``f(rom, 1.2)`` and ``f(rom, vac=1.2)`` share a result.
    An argument with a ``memo_key()`` method (a ROM: :func:`beamgyro.rom.build.rom_key`, a
    Device: its serialisation) is keyed by it; other
    arguments must be numbers, strings, None, sequences of them or dataclasses. A call that
    raises is not cached; the result is shared, so it must not be mutated.

    Parameters
    ----------
    fn : callable
        A deterministic analysis.
    *args
        Its positional arguments.
    **kwargs
        Its keyword arguments.

    Returns
    -------
    object
        The (shared, not to be mutated) result.
    """
    try:
        sig: inspect.Signature | None = inspect.signature(fn)
    except (TypeError, ValueError):  # no introspectable signature: key on the call as given
        sig = None
    if sig is not None:
        bound = sig.bind(*args, **kwargs)
        bound.apply_defaults()
        items: tuple = tuple((k, _arg_key(v)) for k, v in bound.arguments.items())
    else:
        items = (tuple(_arg_key(a) for a in args),
                 tuple(sorted((k, _arg_key(v)) for k, v in kwargs.items())))
    key = (getattr(fn, "__module__", ""), getattr(fn, "__qualname__", repr(fn)), items)
    hit = _RESULTS.get_lru(key)
    if hit is not MISSING:
        return hit
    out = fn(*args, **kwargs)
    _RESULTS.put(key, out)
    return out


def _arg_key(value: Any) -> Hashable:
    key = getattr(value, "memo_key", None)
    if callable(key) and not isinstance(value, type):  # a ROM, a Device: their canonical key
        return (type(value).__name__,) + tuple(key())
    return _freeze(value)
