"""The one base of every result type: a short repr, a notebook table, the JSON / netCDF plumbing.

Every analysis returns a frozen dataclass declared as::

    @dataclass(frozen=True, eq=False, repr=False)
    class StaticResult(Result):
        ...

and :class:`Result` gives it, in the manner of SciPy's ``OptimizeResult`` and xarray:

* a short :meth:`~Result.__repr__`: the class name, ``success`` and ``message`` (truncated)
  where the result has them, then every field as a scalar value, ``array(shape, dtype)``,
  ``dict(keys…)`` or ``list(n)`` — at most :data:`REPR_LINES` lines, never an array's values;
* :meth:`~Result._repr_html_`: the same summary as a small HTML table for notebooks (escaped);
* identity equality: ``eq=False`` leaves :meth:`object.__eq__` and :meth:`object.__hash__`,
  so ``a == b`` is a bool that never raises on array fields ("the truth value of an array is
  ambiguous"); compare results by their numbers (``to_dict()``) where that is meant;
* :meth:`~Result.to_dict` (the JSON shape; a class with its own keeps it, the default is
  every field made strict JSON by the one sanitiser :func:`beamgyro._core.serialize.jsonable`),
  :meth:`~Result.to_json` (a string, or the file written atomically by
  :func:`beamgyro._core.files.atomic_write`) and :meth:`~Result.save` (netCDF-4 of the class'
  own ``to_xarray()`` by :func:`beamgyro._core.serialize.write_netcdf`, atomic as well).

``repr=False`` in the decorator matters: without it the dataclass writes its own ``__repr__``
over the base's. The base has no fields and no ``__init__``; it works for any class whose
state is its dataclass fields (or, for a ``dict`` subclass, its items).
"""

from __future__ import annotations

import dataclasses
import html
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["REPR_LINES", "REPR_WIDTH", "Result", "result_items", "summarize"]

#: most lines of a result's repr (the header included)
REPR_LINES = 10
#: width at which the fields of a repr wrap onto the next line
REPR_WIDTH = 100
_MESSAGE_CHARS = 80  # of the message in the repr's header
_TEXT_CHARS = 40  # of any other text field
_KEYS_SHOWN = 4  # keys of a dict named in its summary
_HTML_MESSAGE_CHARS = 500
_HEADER = ("success", "message")
_MISSING = object()


def _short(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, the cut marked by an ellipsis."""
    return text if len(text) <= limit else text[:limit - 1] + "…"


def summarize(value: Any) -> str:
    """A one-line summary of a field's value, never the values of an array.

    Parameters
    ----------
    value : object
        A field of a result.

    Returns
    -------
    str
        A number or boolean as itself (floats to 6 significant digits), text quoted (cut at
        40 characters), ``array(shape, dtype)``, ``dict(key, …)``, ``list(n)``, a short tuple
        of numbers as itself, a nested result or other object as ``ClassName(…)``.

    Examples
    --------
    >>> import numpy as np
    >>> summarize(np.zeros((3, 101)))
    'array((3, 101), float64)'
    >>> summarize({"a": 1, "b": 2})
    'dict(a, b)'
    >>> summarize(0.1234567891)
    '0.123457'
    """
    if value is None:
        return "None"
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, complex | np.complexfloating):
        return f"{complex(value):.4g}"
    if isinstance(value, str):
        return repr(_short(value, _TEXT_CHARS))
    if isinstance(value, os.PathLike):
        return repr(_short(os.fspath(value), _TEXT_CHARS))
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return summarize(value[()])
        return f"array({value.shape}, {value.dtype})"
    if isinstance(value, Mapping):
        keys = [_short(str(k), 20) for k in list(value)[:_KEYS_SHOWN]]
        more = len(value) - len(keys)
        return f"dict({', '.join(keys)}{f', …+{more}' if more else ''})"
    if isinstance(value, tuple) and 0 < len(value) <= 4 and all(
            isinstance(v, int | float | np.integer | np.floating) for v in value):
        return "(" + ", ".join(summarize(v) for v in value) + ("," if len(value) == 1 else "") \
            + ")"
    if isinstance(value, list | tuple | set | frozenset):
        return f"{type(value).__name__}({len(value)})"
    return f"{type(value).__name__}(…)"


def result_items(result: Any, *, every: bool = False) -> list[tuple[str, Any]]:
    """The ``(name, value)`` pairs of a result: its dataclass fields, or a dict's items.

    Parameters
    ----------
    result : object
        A dataclass instance or a mapping.
    every : bool, optional
        Include the fields declared with ``field(repr=False)`` (default: only those shown).

    Returns
    -------
    list of tuple
        The pairs, in declaration order.
    """
    if dataclasses.is_dataclass(result) and not isinstance(result, type):
        return [(f.name, getattr(result, f.name)) for f in dataclasses.fields(result)
                if every or f.repr]
    if isinstance(result, Mapping):
        return [(str(k), v) for k, v in result.items()]
    return list(vars(result).items())


def _plain(value: Any) -> Any:
    """``value`` as nested dicts and lists for :func:`~beamgyro._core.serialize.jsonable`.

    Objects with ``to_dict()`` give it (a nested result keeps its JSON shape), other
    dataclasses their fields, complex numbers and arrays ``{"real": ..., "imag": ...}``
    (JSON has no complex numbers), paths their text.
    """
    if isinstance(value, type):
        return value
    if callable(getattr(value, "to_dict", None)):
        return value.to_dict()
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if (isinstance(value, np.ndarray) and np.iscomplexobj(value)) or isinstance(
            value, complex | np.complexfloating):
        return {"real": np.real(value), "imag": np.imag(value)}
    if isinstance(value, np.ndarray) and value.dtype == object:
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


class Result:
    """Base of every result type: short repr, HTML table, identity equality, JSON and netCDF.

    A plain mixin without fields, for frozen dataclasses declared with
    ``@dataclass(frozen=True, eq=False, repr=False)`` (module doc): ``eq=False`` keeps
    identity equality, ``repr=False`` keeps :meth:`__repr__`. A class with its own
    ``to_dict()`` (its JSON shape) or ``to_xarray()`` (its labelled dataset) keeps them;
    :meth:`to_json` and :meth:`save` use them.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> import numpy as np
    >>> @dataclass(frozen=True, eq=False, repr=False)
    ... class Curve(Result):
    ...     x: np.ndarray
    ...     success: bool
    ...     message: str
    >>> c = Curve(np.zeros(10_000), True, "ok")
    >>> c
    Curve(success=True, message='ok')
      x=array((10000,), float64)
    >>> c == Curve(c.x, True, "ok")
    False
    >>> c.to_json(indent=None)[:24]
    '{"x": [0.0, 0.0, 0.0, 0.'
    """

    __slots__ = ()

    def _field(self, name: str) -> Any:
        if isinstance(self, Mapping):
            return self.get(name, _MISSING)
        return getattr(self, name, _MISSING)

    def _header(self) -> tuple[list[str], dict[str, Any]]:
        """The header items (``success``, ``message``) and their values, where present."""
        values = {k: self._field(k) for k in _HEADER}
        return [k for k in _HEADER if values[k] is not _MISSING], values

    def __repr__(self) -> str:
        """``ClassName(success=..., message='...')`` and the fields, at most 10 lines.

        The header names ``success`` and ``message`` where the result has them (the class
        name alone otherwise); the fields follow, wrapped at :data:`REPR_WIDTH`, the last line
        counting those left out.
        """
        names, values = self._header()
        head = []
        for k in names:
            v = values[k]
            head.append(f"{k}={_short(v, _MESSAGE_CHARS)!r}" if isinstance(v, str)
                        else f"{k}={summarize(v)}")
        lines = [f"{type(self).__name__}({', '.join(head)})" if head else type(self).__name__]
        items = [f"{k}={summarize(v)}" for k, v in result_items(self) if k not in names]
        line = ""
        for i, item in enumerate(items):
            if line and len(line) + 2 + len(item) > REPR_WIDTH - 3:  # "  " + line + ","
                if len(lines) == REPR_LINES - 1:  # the last line says what is left out
                    line = f"{line}, … {len(items) - i} more"
                    break
                lines.append("  " + line + ",")
                line = ""
            line = f"{line}, {item}" if line else item
        if line:
            lines.append("  " + line)
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        """The summary as an HTML table (Jupyter): class, success and message, each field."""
        esc = html.escape
        names, values = self._header()
        caption = f"<b>{esc(type(self).__name__)}</b>"
        if "success" in names:
            caption += f" success={esc(summarize(values['success']))}"
        if "message" in names:
            msg = values["message"]
            msg = msg if isinstance(msg, str) else summarize(msg)
            caption += f": {esc(_short(msg, _HTML_MESSAGE_CHARS))}"
        rows = "".join(f"<tr><th style='text-align:left'>{esc(k)}</th>"
                       f"<td style='text-align:left'><code>{esc(summarize(v))}</code></td></tr>"
                       for k, v in result_items(self) if k not in names)
        return (f"<table class='beamgyro-result'><caption style='text-align:left'>{caption}"
                f"</caption><tbody>{rows}</tbody></table>")

    def to_dict(self) -> dict:
        """The JSON shape: every field, strict JSON (NaN and ±inf as null).

        Nested results give their own ``to_dict()``; complex values ``{"real", "imag"}``.

        Returns
        -------
        dict
            Built by the one sanitiser :func:`beamgyro._core.serialize.jsonable`.
        """
        from beamgyro._core.serialize import jsonable

        return jsonable({k: _plain(v) for k, v in result_items(self, every=True)})

    def to_json(self, path: str | os.PathLike | None = None, *,
                indent: int | None = 2) -> str | Path:
        """:meth:`to_dict` as strict JSON text, or written to ``path`` atomically.

        Parameters
        ----------
        path : str or os.PathLike, optional
            The file to write (replaced atomically: a reader sees the old or the new file,
            a failed write leaves the old one); None: return the text.
        indent : int or None, optional
            Indentation of the JSON text (None: one line).

        Returns
        -------
        str or pathlib.Path
            The JSON text, or ``path`` once written.
        """
        from beamgyro._core.serialize import jsonable

        text = json.dumps(jsonable(self.to_dict()), indent=indent, allow_nan=False)
        if path is None:
            return text
        from beamgyro._core.files import atomic_write

        return atomic_write(path, text + "\n")

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``to_xarray()`` to ``path`` as netCDF-4, atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (``.nc``); its folder must exist.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        TypeError
            The result has no ``to_xarray()``.
        """
        from beamgyro._core.serialize import write_netcdf

        return write_netcdf(self, path)
