"""Figures of the shooting capability (thesis Figs. 5.1-5.7 kinds and Floquet multipliers)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from beamgyro.rom.response import ResponseBranch, ResponseResult
from beamgyro.shooting import Orbit

__all__ = ["floquet_diagram", "orbit_portraits", "shooting_response"]

_AXIS_LABEL = {"sigma_hz": "detuning σ [Hz]", "vac_v": "V_AC [V]"}


def _segments(x: np.ndarray, y: np.ndarray, stable: np.ndarray):
    """Split a branch into runs of equal stability: yields (x, y, stable)."""
    if len(x) == 0:
        return
    start = 0
    for i in range(1, len(x) + 1):
        if i == len(x) or stable[i] != stable[start]:
            # overlap one point so the curve is continuous
            stop = min(i + 1, len(x))
            yield x[start:stop], y[start:stop], bool(stable[start])
            start = i


def _branches(obj: ResponseResult | ResponseBranch | Sequence[ResponseBranch]
              ) -> list[ResponseBranch]:
    if isinstance(obj, ResponseResult):
        return list(obj.branches)
    if isinstance(obj, ResponseBranch):
        return [obj]
    return list(obj)


def shooting_response(
    results: Mapping[str, ResponseResult],
    references: Mapping[str, ResponseResult | ResponseBranch] | None = None,
    *,
    reference_label: str = "perturbation",
    hlines: Mapping[str, float] | None = None,
    quantity: str = "amplitude",
) -> Figure:
    """Shooting frequency- or force-response (Figs. 5.1-5.5 kind), drive and sense columns.

    One row per entry of ``results`` (label → shooting result); stable orbits solid, unstable
    dashed red, cyclic folds ×, period-doubling / Neimark-Sacker / contact points marked;
    ``references[label]`` (e.g. the perturbation solution) drawn as open circles.
    ``hlines`` (label → gap fraction) are horizontal lines on the drive panels (physical limit,
    static saddle). ``quantity``: "amplitude" (max over the period, static part included) or
    "dynamic" ((max − min)/2).

    Parameters
    ----------
    results : mapping of str to ResponseResult
        Label to shooting result, one row each.
    references : mapping, optional
        Label to a reference result or branch drawn as open circles.
    reference_label : str, optional
        Legend label of the references.
    hlines : mapping of str to float, optional
        Label to gap fraction of horizontal lines on the drive panels.
    quantity : {"amplitude", "dynamic"}, optional
        Max over the period (static part included) or (max − min)/2.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    labels = list(results)
    fig, axs = plt.subplots(len(labels), 2, figsize=(10.5, 3.1 * len(labels)), squeeze=False)
    key = "" if quantity == "amplitude" else "_dynamic"
    for row, label in zip(axs, labels, strict=True):
        res = results[label]
        for col, axis in enumerate(("drive", "sense")):
            ax = row[col]
            attr = f"{axis}{key}_amplitude"
            pname = "sigma_hz"
            for b in res.branches:
                pname = b.parameter_name
                y = np.asarray(getattr(b, attr))
                for xs, ys, st in _segments(np.asarray(b.parameter), y, np.asarray(b.stable)):
                    ax.plot(xs, ys, "-" if st else "--", color="k" if st else "C3", lw=1.3)
            for f in res.folds:
                ax.plot(f.parameter, getattr(f, f"{axis}_amplitude"), "x", color="C0", ms=8,
                        mew=2)
            for sp in res.special_points:
                mk = {"contact": "v", "period-doubling": "s", "neimark-sacker": "D"}.get(
                    sp.kind, "o")
                ax.plot(sp.parameter, getattr(sp, f"{axis}_amplitude"), mk, color="C4", ms=6)
            if references and label in references:
                for rb in _branches(references[label]):
                    y = np.asarray(getattr(rb, attr))
                    step = max(1, len(y) // 45)
                    st = np.asarray(rb.stable)
                    px = np.asarray(rb.parameter)[::step]
                    ax.plot(px, y[::step], "o", mfc="none", ms=5,
                            color="C2", label=reference_label)
                    uns = ~st[::step]
                    if np.any(uns):
                        ax.plot(px[uns], y[::step][uns], "o", mfc="none", ms=5, color="C3")
            if col == 0 and hlines:
                styles = ("-", "-.", ":")
                for k, (name, val) in enumerate(hlines.items()):
                    ax.axhline(val, ls=styles[k % 3], color="C3" if k == 0 else "0.4", lw=0.9,
                               label=f"{name} = {val:.3g}")
            ax.set_xlabel(_AXIS_LABEL.get(pname, pname))
            sym = "w_c" if axis == "drive" else "v_c"
            ax.set_ylabel(f"{sym} {'max' if not key else '(max − min)/2'} [gap]")
            ax.set_title(f"{label}: {axis}", fontsize=9)
            ax.grid(alpha=0.3)
            handles, names = ax.get_legend_handles_labels()
            if handles:
                uniq = dict(zip(names, handles, strict=True))
                ax.legend(uniq.values(), uniq.keys(), fontsize=7)
    fig.tight_layout()
    return fig


def orbit_portraits(panels: Mapping[str, Sequence[Orbit]], *, ncols: int = 2) -> Figure:
    """Steady-state orbits, sense v_c vs drive w_c (Figs. 5.6-5.7 kind).

    ``panels[label]`` lists the orbits at one point (e.g. ``OrbitsResult.orbits``): stable
    solid, unstable dashed red; the start of the period (forcing phase 0) is a dot.

    Parameters
    ----------
    panels : mapping of str to sequence of PeriodicOrbit
        Label to the orbits at one point (e.g. ``OrbitsResult.orbits``).
    ncols : int, optional
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    labels = list(panels)
    nrows = max(1, int(np.ceil(len(labels) / ncols)))
    fig, axs = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axs.ravel()[len(labels):]:
        ax.set_visible(False)
    for ax, label in zip(axs.ravel(), labels, strict=False):
        for k, o in enumerate(panels[label]):
            if not o.success:
                continue
            color = f"C{k % 3}" if o.stable else "C3"
            ax.plot(o.drive, o.sense, "-" if o.stable else "--", color=color, lw=1.3,
                    label=f"{'stable' if o.stable else 'unstable'}, w_c,max = {o.drive_max:.3f}")
            ax.plot(o.drive[0], o.sense[0], "o", color=color, ms=4)
        ax.set_xlabel("drive w_c [gap]")
        ax.set_ylabel("sense v_c [gap]")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def floquet_diagram(
    orbits: Mapping[str, Sequence[Orbit]] | Sequence[Orbit],
    branch: ResponseResult | None = None,
) -> Figure:
    """Floquet multipliers in the complex plane with the unit circle (+ ``max |μ|`` along a branch).

    Left: the multipliers of each orbit (stable orbits filled markers, unstable open) with the
    whole unit circle; middle: the same zoomed on the multipliers (lightly damped orbits sit
    just inside the circle). Right (if ``branch`` is given): ``max |μ|`` along the branch vs its
    parameter; it crosses 1 at the cyclic folds (dotted).

    Parameters
    ----------
    orbits : sequence of PeriodicOrbit or mapping
        The orbits, or label to orbits.
    branch : ResponseResult, optional
        A response whose ``max |μ|`` is drawn against its parameter.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    groups = orbits if isinstance(orbits, Mapping) else {"orbits": list(orbits)}
    ncols = 3 if branch is not None else 2
    fig, axs = plt.subplots(1, ncols, figsize=(4.4 * ncols, 4.0), squeeze=False)
    ax_full, ax_zoom = axs[0][0], axs[0][1]
    th = np.linspace(0, 2 * np.pi, 400)
    markers = ("o", "s", "^", "D", "v", "P")
    zoom_pts = []
    for ax in (ax_full, ax_zoom):
        ax.plot(np.cos(th), np.sin(th), "-", color="0.5", lw=0.9)
        ax.axhline(0, color="0.85", lw=0.6)
        ax.axvline(0, color="0.85", lw=0.6)
    for g, (label, group) in enumerate(groups.items()):
        for k, o in enumerate(group):
            mu = np.asarray(o.multipliers)
            if not np.all(np.isfinite(mu)):
                continue
            color = f"C{(g * 3 + k) % 10}"
            name = (f"{label}: {'stable' if o.stable else 'unstable'} "
                    f"(w_c,max {o.drive_max:.3f})")
            for ax in (ax_full, ax_zoom):
                ax.plot(mu.real, mu.imag, markers[k % 6], color=color,
                        mfc=color if o.stable else "none", ms=6, label=name if ax is ax_full
                        else None)
            zoom_pts.append(mu)
    ax_full.set_aspect("equal")
    ax_full.set_xlim(-1.25, 1.25)
    ax_full.set_ylim(-1.25, 1.25)
    ax_full.set_title("Floquet multipliers", fontsize=9)
    ax_full.set_xlabel("Re μ")
    ax_full.set_ylabel("Im μ")
    ax_full.legend(fontsize=6, loc="lower left")
    if zoom_pts:
        allmu = np.concatenate(zoom_pts)
        cx, cy = float(np.mean(allmu.real)), 0.0
        span = max(0.02, 1.3 * float(np.max(np.abs(allmu - cx))))
        ax_zoom.set_xlim(cx - span, cx + span)
        ax_zoom.set_ylim(cy - span, cy + span)
    ax_zoom.set_aspect("equal")
    ax_zoom.set_title("zoom near the unit circle", fontsize=9)
    ax_zoom.set_xlabel("Re μ")
    if branch is not None:
        ax = axs[0][2]
        for b in branch.branches:
            if b.multipliers_abs_max is None:
                continue
            for xs, ys, st in _segments(np.asarray(b.parameter), b.multipliers_abs_max,
                                        np.asarray(b.stable)):
                ax.plot(xs, ys, "-" if st else "--", color="k" if st else "C3", lw=1.2)
            pname = b.parameter_name
            ax.set_xlabel(_AXIS_LABEL.get(pname, pname))
        for f in branch.folds:
            ax.axvline(f.parameter, color="C0", lw=0.8, ls=":")
        ax.axhline(1.0, color="0.4", lw=0.8)
        ax.set_ylabel("max |μ|")
        ax.set_title("largest multiplier along the branch (folds dotted)", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
