"""Figures of branch switching: the switched branches next to the branch they were born on."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from beamgyro.rom.response import ResponseResult

__all__ = ["switched_branches"]

_PERIOD_COLORS = {1: "tab:blue", 2: "tab:orange", 4: "tab:green", 8: "tab:purple"}
_MARKERS = {"period-doubling": "D", "branch-point": "s", "neimark-sacker": "o", "fold": "x",
            "contact": "|"}


def switched_branches(result: ResponseResult, title: str | None = None,
                      margin: float = 0.3) -> Figure:
    """Drive response around the switched branches (one colour per period multiple).

    Solid: stable; dotted: unstable. Special points: ◇ period-doubling, □ branch point,
    ○ Neimark-Sacker, × fold, vertical bar: contact. The window spans the branches with
    ``period_multiple`` > 1, widened by ``margin`` of their parameter range (the whole
    response when there is none).

    Parameters
    ----------
    result : ResponseResult
        A shooting response with switched branches (``switch=True``).
    title : str, optional
        Title of the figure.
    margin : float, optional
        Widening of the window, as a fraction of the switched branches' parameter range.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    switched = [b for b in result.branches if b.period_multiple != 1]
    lo, hi = -math.inf, math.inf
    if switched:
        p = np.concatenate([b.parameter for b in switched])
        w = max(float(p.max() - p.min()), 1e-6)
        lo, hi = float(p.min()) - margin * w, float(p.max()) + margin * w
    labeled: set[int] = set()
    for b in result.branches:
        keep = (b.parameter >= lo) & (b.parameter <= hi)
        if not np.any(keep):
            continue
        color = _PERIOD_COLORS.get(b.period_multiple, "tab:red")
        par, amp, st = b.parameter, b.drive_amplitude, np.asarray(b.stable, bool)
        idx = np.flatnonzero(keep)
        cuts = np.flatnonzero(np.diff(st[idx].astype(int)) != 0) + 1
        for seg in np.split(idx, cuts):
            if seg.size == 0:
                continue
            lab = None
            if b.period_multiple not in labeled:
                labeled.add(b.period_multiple)
                lab = f"period {b.period_multiple}T"
            ext = np.arange(seg[0], min(seg[-1] + 2, par.size))  # join the segments
            ax.plot(par[ext], amp[ext], "-" if st[seg[0]] else ":", color=color, lw=1.4,
                    label=lab)
    for pt in [*result.folds, *result.special_points]:
        if lo <= pt.parameter <= hi:
            ax.plot(pt.parameter, pt.drive_amplitude, _MARKERS.get(pt.kind, "+"), mfc="none",
                    color=_PERIOD_COLORS.get(pt.period_multiple, "k"), ms=6)
    unit = "σ [Hz]" if result.kind == "frequency-response" else "V_AC [V]"
    ax.set_xlabel(unit)
    ax.set_ylabel("max w_c over the orbit [gap fraction]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or f"{result.kind}: switched branches", fontsize=10)
    fig.tight_layout()
    return fig
