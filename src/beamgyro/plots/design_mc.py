"""Figures of the fabrication-tolerance and optimisation capability (issue 12): Monte-Carlo
histograms with the spec limits, Sobol' index bars, the Pareto front, the convergence of a
single-objective optimisation."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["montecarlo_histograms", "optimization_history", "pareto_front", "sobol_bars"]


def montecarlo_histograms(result: Any, metrics: Sequence[str] | None = None,
                          bins: int = 30) -> Figure:
    """Histogram of each metric of a :class:`~beamgyro.design.montecarlo.MonteCarloResult`.

    With its spec limits (red dashed) and the 5 / 95 % percentiles (grey dotted); the Sobol'
    total indices as a last panel when the result has them.

    Parameters
    ----------
    result : MonteCarloResult
        The Monte Carlo result.
    metrics : sequence of str, optional
        Metrics to draw (default: every metric of ``result.stats``).
    bins : int, optional
        Number of histogram bins.

    Returns
    -------
    Figure
        One panel per metric (up to three per row), titled with the yield.
    """
    names = list(metrics or result.stats)
    extra = 1 if result.sensitivity is not None else 0
    n = len(names) + extra
    ncols = min(3, n)
    nrows = math.ceil(n / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
    flat = list(axs.ravel())
    spec = result.yield_result.spec
    for ax, name in zip(flat, names, strict=False):
        s = result.stats[name]
        v = np.asarray(result.dataset[name].values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=bins, color="C0", alpha=0.8)
        for k, p in enumerate((s.p05, s.p95)):
            if math.isfinite(p):
                ax.axvline(p, color="0.4", ls=":", lw=1,
                           label=f"{'p05' if k == 0 else 'p95'} = {p:.4g}")
        for c in (spec.constraints if spec is not None else ()):
            if c.metric == name:
                ax.axvline(c.limit, color="C3", ls="--", lw=1.5, label=c.label)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        unit = "" if s.units in ("1", "") else f" [{s.units}]"
        ax.set_xlabel(f"{name}{unit}")
        ax.set_ylabel("designs")
        ax.set_title(f"{name}: {s.failed} failed of {s.valid + s.failed}", fontsize=8)
        ax.grid(alpha=0.3)
    if extra:
        _sobol_axes(flat[len(names)], result.sensitivity, total=True)
    for ax in flat[n:]:
        ax.set_visible(False)
    fig.suptitle(f"Monte Carlo, {result.options.samples} designs: yield "
                 f"{result.yield_fraction:.3g}", fontsize=10)
    fig.tight_layout()
    return fig


def _sobol_axes(ax: Any, sens: Any, total: bool = True) -> None:
    values = sens.total if total else sens.first_order
    conf = sens.total_conf if total else sens.first_order_conf
    k = len(sens.factors)
    width = 0.8 / max(1, len(sens.metrics))
    x = np.arange(k)
    for i, m in enumerate(sens.metrics):
        ax.bar(x + i * width, np.nan_to_num(values[i]), width, yerr=np.nan_to_num(conf[i]),
               label=m, capsize=2)
    ax.set_xticks(x + width * (len(sens.metrics) - 1) / 2, sens.factors, rotation=20,
                  fontsize=7, ha="right")
    ax.set_ylabel("total Sobol' index S_T" if total else "first-order Sobol' index S_1")
    # the axis from the data: small-sample estimates (and their error bars) can exceed 1 or
    # fall below 0, and a bar must not be clipped
    top = np.nan_to_num(np.asarray(values, float) + np.abs(np.asarray(conf, float)))
    low = np.nan_to_num(np.asarray(values, float) - np.abs(np.asarray(conf, float)))
    ax.set_ylim(min(0.0, 1.05 * float(np.min(low, initial=0.0))),
                max(1.05, 1.05 * float(np.max(top, initial=0.0))))
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=6)


def sobol_bars(sens: Any) -> Figure:
    """First-order and total Sobol' indices of each metric to each factor.

    Bars with the bootstrap confidence half-widths.

    Parameters
    ----------
    sens : SensitivityResult
        A :class:`~beamgyro.design.sensitivity.SensitivityResult`.

    Returns
    -------
    Figure
        Two panels: first-order S_1 and total S_T, one bar group per factor.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 3.8))
    _sobol_axes(a1, sens, total=False)
    _sobol_axes(a2, sens, total=True)
    fig.tight_layout()
    return fig


def pareto_front(result: Any) -> Figure:
    """The Pareto front of a two-objective :class:`~beamgyro.design.optimize.OptimizeResult`.

    The nondominated designs; the chosen one marked.

    Parameters
    ----------
    result : OptimizeResult
        The optimisation result (its ``pareto_objectives`` and ``objective``).

    Returns
    -------
    Figure
        The front in the first two objectives with the written design starred (no curve
        with fewer than two objectives).
    """
    fig, ax = plt.subplots(figsize=(5.0, 4.0))
    f = np.asarray(result.pareto_objectives, dtype=float)
    names = list(result.objectives)
    if f.ndim == 2 and f.shape[1] >= 2:
        order = np.argsort(f[:, 0])
        ax.plot(f[order, 0], f[order, 1], "o-", ms=4, label="Pareto front")
        best = np.asarray([result.objective[n] for n in names[:2]], dtype=float)
        ax.plot(*best, "r*", ms=12, label="written design")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def optimization_history(result: Any) -> Figure:
    """Convergence of a single-objective :class:`~beamgyro.design.optimize.OptimizeResult`.

    The best feasible value of the objective against the number of designs evaluated (one
    point per population), the chosen design's value as a dashed line.

    Parameters
    ----------
    result : OptimizeResult
        The optimisation result (its ``history``, ``objectives`` and ``objective``).

    Returns
    -------
    Figure
        The convergence curve (empty axes when no population was evaluated).
    """
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    h = np.asarray(result.history, dtype=float).reshape(-1, 2)
    name = result.objectives[0] if result.objectives else "objective"
    if len(h):
        ax.plot(h[:, 0], h[:, 1], "o-", ms=4, label=f"best feasible {name}")
    if name in result.objective:
        ax.axhline(result.objective[name], color="r", ls="--", lw=1,
                   label=f"chosen design: {result.objective[name]:.4g}")
    ax.set_xlabel("designs evaluated")
    ax.set_ylabel(name)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
