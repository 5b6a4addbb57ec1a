"""Figures of the bifurcation capability: fold loci, parameter responses, the operating map."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

__all__ = ["fold_locus", "operating_map", "parameter_response"]

_LABELS = {"sigma_hz": "detuning σ [Hz]", "vac_v": "V_AC [V]", "drive_dc_v": "drive DC [V]",
           "sense_dc_v": "sense DC [V]", "rate_deg_s": "rotation rate [deg/s]",
           "quality_factor": "quality factor Q"}
_STYLE = {"perturbation": dict(color="tab:blue", ls="-"),
          "shooting": dict(color="tab:red", ls="--")}
_REGION_COLORS = ("#d9f0d3", "#fee391", "#fdae6b", "#de2d26", "#bdbdbd")


def _draw_locus(ax: Any, res: Any, label: str | None = None) -> None:
    from beamgyro.bifurcation import PARAMETERS

    style = _STYLE.get(res.method, {})
    for k, b in enumerate(res.branches):
        ax.plot(b.p1, b.p2, lw=1.6, label=(label or res.method) if k == 0 else None, **style)
    for tp in res.turning_points:
        ax.plot(*tp, "v", ms=5, color=style.get("color", "k"))
    for c in res.cusps:
        ax.plot(c.p1, c.p2, "o", ms=6, mfc="white", mec=style.get("color", "k"))
        # every further cusp label on these axes one line lower, with a leader line: the
        # cusps of two methods lie close together
        k = sum(1 for t in ax.texts if t.get_text().startswith("cusp"))
        ax.annotate(f"cusp ({c.p1:.4g}, {c.p2:.4g})", (c.p1, c.p2), fontsize=7,
                    color=style.get("color", "k"), xytext=(6, -12 - 12 * k),
                    textcoords="offset points",
                    arrowprops=dict(arrowstyle="-", lw=0.5, color="0.5") if k else None)
    ax.set_xlabel(_LABELS.get(PARAMETERS[res.parameters[0]].key, res.parameters[0]))
    ax.set_ylabel(_LABELS.get(PARAMETERS[res.parameters[1]].key, res.parameters[1]))


def fold_locus(results: Any | Mapping[str, Any]) -> Figure:
    """Fold loci (p1, p2) with cusps (one result or ``{label: result}``), and drive_max.

    Parameters
    ----------
    results : FoldLocusResult or mapping of str to FoldLocusResult
        One locus (labelled by its method) or several by label.

    Returns
    -------
    Figure
        Left: the curves of folds in (p1, p2) with cusps (circles) and turning points
        (triangles); right: max w_c at the folds [gap fraction] against p1.
    """
    res = dict(results) if isinstance(results, Mapping) else {results.method: results}
    fig, axs = plt.subplots(1, 2, figsize=(10.5, 4.0))
    for label, r in res.items():
        _draw_locus(axs[0], r, label)
        style = _STYLE.get(r.method, {})
        for b in r.branches:
            axs[1].plot(b.p1, b.drive_max, lw=1.4, **style)
    axs[0].set_title("fold locus (jump points) and cusp")
    axs[1].set_xlabel(axs[0].get_xlabel())
    axs[1].set_ylabel("max w_c at the fold [gap fraction]")
    axs[1].set_title("amplitude at the folds")
    for ax in axs:
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def parameter_response(result: Any, device: Any = None) -> Figure:
    """Drive and sense response against an operating-point field (a ResponseResult).

    Parameters
    ----------
    result : ResponseResult
        A :func:`~beamgyro.bifurcation.parameter_response` result.
    device : Device, optional
        Passed to :func:`beamgyro.plots.response_curves` (limit lines).

    Returns
    -------
    Figure
        The response panels with the parameter (name and unit) on the x axes.
    """
    from beamgyro.plots.response import response_curves

    fig = response_curves(result, device=device)
    pname = result.branches[0].parameter_name if result.branches else ""
    for ax in fig.axes:
        ax.set_xlabel(_LABELS.get(pname, pname))
    return fig


def operating_map(result: Any) -> Figure:
    """Regions of the (σ, V_AC) plane, fold loci with cusps, basin-integrity contours.

    Parameters
    ----------
    result : OperatingMapResult
        An :func:`~beamgyro.bifurcation.operating_map` result.

    Returns
    -------
    Figure
        The region map with the loci and, when computed, the basin integrity (contours, or
        values on a grid too small for contours).
    """
    from beamgyro.bifurcation import REGIONS

    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    cmap = ListedColormap(_REGION_COLORS)
    s, v = result.sigma_hz, result.vac_v
    ds = (s[1] - s[0]) / 2 if s.size > 1 else 0.5
    dv = (v[1] - v[0]) / 2 if v.size > 1 else 0.5
    ax.imshow(result.labels, origin="lower", aspect="auto", cmap=cmap, vmin=-0.5,
              vmax=len(REGIONS) - 0.5, extent=(s[0] - ds, s[-1] + ds, v[0] - dv, v[-1] + dv),
              interpolation="nearest")
    for r in result.loci.values():
        _draw_locus(ax, r)
    integ = np.asarray(result.basin_integrity, dtype=float)
    if integ.size and np.any(np.isfinite(integ)) and min(integ.shape) >= 2:
        cs = ax.contour(result.basin_sigma_hz, result.basin_vac_v, integ,
                        levels=[0.1, 0.3, 0.5, 0.7], colors="k", linewidths=0.8)
        ax.clabel(cs, fontsize=7, fmt="%.1f")
    elif integ.size:
        for j, vv in enumerate(result.basin_vac_v):
            for i, ss in enumerate(result.basin_sigma_hz):
                if np.isfinite(integ[j, i]):
                    ax.annotate(f"{integ[j, i]:.2f}", (ss, vv), fontsize=7, ha="center")
    ax.set_xlim(s[0] - ds, s[-1] + ds)
    ax.set_ylim(v[0] - dv, v[-1] + dv)
    handles = [Patch(color=c, label=n) for c, n in zip(_REGION_COLORS, REGIONS, strict=True)]
    h2, l2 = ax.get_legend_handles_labels()
    ax.legend(handles=handles + h2, fontsize=7, loc="upper left")
    ax.set_title("operating map (contours: basin integrity of the safe attractor)", fontsize=9)
    ax.set_xlabel("detuning σ [Hz]")
    ax.set_ylabel("V_AC [V]")
    fig.tight_layout()
    return fig
