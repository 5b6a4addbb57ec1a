"""Figures of the design space: sweep maps (a metric over two varied fields) and lines."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["sweep_map"]

#: display scale of SI field units
_DISPLAY = {"m": (1e6, "µm"), "Pa": (1e-9, "GPa"), "rad/s": (180.0 / np.pi, "°/s"),
            "kg": (1e12, "ng")}


def _axis(ds: Any, name: str) -> tuple[np.ndarray, str]:
    c = ds[name]
    unit = str(c.attrs.get("units", ""))
    scale, shown = _DISPLAY.get(unit, (1.0, unit))
    label = f"{c.attrs.get('long_name', name)} [{shown}]" if shown and shown != "1" else \
        str(c.attrs.get("long_name", name))
    return np.asarray(c.values, dtype=float) * scale, label


def _label(da: Any, name: str) -> str:
    unit = str(da.attrs.get("units", ""))
    return f"{name} [{unit}]" if unit and unit != "1" else name


def sweep_map(ds: Any, metrics: str | Sequence[str], fields: Sequence[str] | None = None
              ) -> Figure:
    """One panel per metric of a sweep dataset (:func:`beamgyro.design.sweep.sweep`).

    A grid over two fields is a colour map (NaN designs blank), over one field a line; a
    quasi-random sweep (dimension ``design``) a scatter over its first two fields coloured
    by the metric (a line of points for one field). ``fields`` picks the axes (default: the
    dataset's ``fields`` attribute, in order).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep dataset (a grid with one dimension per field, or along ``design``).
    metrics : str or sequence of str
        The metric variables plotted, one panel each.
    fields : sequence of str, optional
        The varied fields on the axes (at most the first two are used; default: the
        dataset's ``fields`` attribute).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per metric, side by side; field axes in display units (µm, GPa, °/s, ng)
        and the metric in its own unit.
    """
    names = [metrics] if isinstance(metrics, str) else list(metrics)
    if fields is None:
        fields = [f for f in str(ds.attrs.get("fields", "")).split(",") if f]
    fields = list(fields)[:2]
    fig, axs = plt.subplots(1, len(names), figsize=(5.2 * len(names), 4.2), squeeze=False)
    for ax, m in zip(axs[0], names, strict=True):
        da = ds[m]
        if len(fields) == 2 and da.ndim == 2 and list(da.dims) == fields:
            x, xl = _axis(ds, fields[1])
            y, yl = _axis(ds, fields[0])
            mesh = ax.pcolormesh(x, y, np.asarray(da.values, dtype=float), shading="auto")
            fig.colorbar(mesh, ax=ax, label=_label(da, m))
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
        elif len(fields) >= 2:
            x, xl = _axis(ds, fields[0])
            y, yl = _axis(ds, fields[1])
            sc = ax.scatter(x.ravel(), y.ravel(), c=np.asarray(da.values, dtype=float).ravel(),
                            s=18)
            fig.colorbar(sc, ax=ax, label=_label(da, m))
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
        else:
            x, xl = _axis(ds, fields[0])
            v = np.asarray(da.values, dtype=float).ravel()
            order = np.argsort(x.ravel())
            ax.plot(x.ravel()[order], v[order], "o-" if da.ndim == 1 and v.size < 60 else "-",
                    ms=3)
            ax.set_xlabel(xl)
            ax.set_ylabel(_label(da, m))
            ax.grid(alpha=0.3)
        ax.set_title(str(da.attrs.get("long_name", m)), fontsize=9)
    fig.tight_layout()
    return fig
