"""Figures of the global-dynamics capability (thesis Figs. 5.8-5.16 kinds)."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from beamgyro.dynamics import BasinResult, SeparatrixResult, SimulationResult

__all__ = ["basin_of_attraction", "phase_portrait", "time_histories", "time_history"]

_ATTRACTOR_COLOURS = ("#9ecae1", "#a1d99b", "#fdd0a2", "#dadaeb", "#c7e9c0", "#fcbba1")
_PULL_IN = "#f4a6a6"
_OTHER = "#ffffff"


def _draw_basin(ax: plt.Axes, b: BasinResult) -> list[Patch]:
    n_att = max(1, len(b.attractors))
    colours = [_OTHER, _PULL_IN] + [_ATTRACTOR_COLOURS[k % 6] for k in range(n_att)]
    img = np.where(b.labels >= 0, b.labels + 2, np.where(b.labels == -1, 1, 0))
    ax.pcolormesh(b.wc, b.wcdot, img, cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=len(colours) - 0.5, shading="nearest", rasterized=True)
    handles = [Patch(color=_PULL_IN, label="pull-in")]
    if b.attractors:
        for k, a in enumerate(b.attractors):
            handles.append(Patch(color=colours[k + 2],
                                 label=f"→ orbit {k} (max w_c {a.drive_amplitude:.3g})"))
            ax.plot(a.poincare[0], a.poincare[1], "k*", ms=9)
    else:
        handles.append(Patch(color=colours[2], label="bounded"))
    return handles


def phase_portrait(sep: SeparatrixResult, basin: BasinResult | None = None,
                   trajectories: Sequence[np.ndarray] = (), energy_levels: int = 0,
                   title: str | None = None) -> Figure:
    """Drive-plane (w_c, ẇ_c) phase portrait: separatrix, C/F and S, optional basin fill.

    ``energy_levels`` > 0 draws that many level sets of the exact energy (undamped case);
    ``trajectories`` are (k, 2) arrays of (w_c, ẇ_c).

    Parameters
    ----------
    sep : SeparatrixResult
        The separatrix (:func:`beamgyro.dynamics.separatrix`).
    basin : BasinResult, optional
        Filled underneath when given.
    trajectories : sequence of ndarray, optional
        (k, 2) arrays of (w_c, ẇ_c) to draw.
    energy_levels : int, optional
        Number of level sets of the exact energy to draw (undamped case).
    title : str, optional
        Title of the figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    handles: list = []
    if basin is not None:
        handles = _draw_basin(ax, basin)
        xlim = (basin.wc[0], basin.wc[-1])
        ylim = (basin.wcdot[0], basin.wcdot[-1])
    else:
        span = sep.saddle[0] - sep.left_turning_point
        xlim = (sep.left_turning_point - 0.15 * span, 1.0)
        ylim = (-1.3 * sep.max_velocity, 1.3 * sep.max_velocity)
    if energy_levels > 0:
        w = np.linspace(xlim[0], min(xlim[1], 0.999), 300)
        v = np.linspace(ylim[0], ylim[1], 300)
        ww, vv = np.meshgrid(w, v)
        e = sep.oscillator.energy(ww, vv)
        e_c = float(sep.oscillator.potential(sep.center[0]))
        levels = np.concatenate([
            e_c + (sep.energy_saddle - e_c) * np.linspace(0.1, 0.9, energy_levels),
            sep.energy_saddle + (sep.energy_saddle - e_c) * np.array([0.3, 0.8, 1.6])])
        ax.contour(ww, vv, e, levels=np.sort(levels), colors="0.55", linewidths=0.6)
    for tr in trajectories:
        ax.plot(tr[:, 0], tr[:, 1], "-", color="0.35", lw=0.6)
    ax.plot(sep.curve[:, 0], sep.curve[:, 1], "k-", lw=1.6,
            label="homoclinic orbit" if not sep.damped else "stable manifold of S")
    for br in sep.branches:
        ax.plot(br[:, 0], br[:, 1], "k--", lw=1.0)
    ax.axvline(sep.saddle[0], ls="-.", color="k", lw=0.8)
    ax.plot(*sep.center, "ko", ms=5)
    ax.plot(*sep.saddle, "ks", ms=5)
    ax.annotate("F" if sep.damped else "C", sep.center, xytext=(6, 6),
                textcoords="offset points")
    ax.annotate("S", sep.saddle, xytext=(6, 6), textcoords="offset points")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_xlabel("w_c [gap fraction]")
    ax.set_ylabel("dw_c/dt̂ [nondimensional]")
    ax.set_title(title or ("undamped-unforced" if not sep.damped else "damped-unforced")
                 + " phase portrait (drive, sense at rest)", fontsize=10)
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + h, fontsize=7, loc="upper left")
    ax.grid(alpha=0.2)
    fig.tight_layout()
    return fig


def basin_of_attraction(basin: BasinResult, separatrix: SeparatrixResult | None = None,
                        title: str | None = None) -> Figure:
    """Basin labels on the (w_c(0), ẇ_c(0)) grid with the attractors' Poincaré points (★).

    Parameters
    ----------
    basin : BasinResult
        The basin (:func:`beamgyro.dynamics.basin`).
    separatrix : SeparatrixResult, optional
        Drawn over the basin when given.
    title : str, optional
        Title of the figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    if separatrix is not None:
        return phase_portrait(separatrix, basin, title=title)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    handles = _draw_basin(ax, basin)
    ax.axvline(basin.saddle[0], ls="-.", color="k", lw=0.8)
    ax.set_xlabel("w_c(0) [gap fraction]")
    ax.set_ylabel("dw_c/dt̂(0) [nondimensional]")
    ax.set_title(title or f"basin: V_AC = {basin.vac_v:g} V, σ = {basin.sigma_hz:g} Hz, "
                 f"safe fraction {basin.safe_fraction:.3f}", fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def _history_row(axs: Sequence[plt.Axes], sim: SimulationResult, last_cycles: int,
                 title: str) -> None:
    cyc = sim.cycles
    ax = axs[0]
    ax.plot(sim.drive, sim.drive_velocity, "-", color="0.75", lw=0.4)
    tail = cyc >= cyc[-1] - last_cycles
    ax.plot(sim.drive[tail], sim.drive_velocity[tail], "k-", lw=1.2, label="final motion")
    for k, a in enumerate(sim.attractors):
        sel = slice(None, None, max(1, len(a.orbit) // 24))
        ax.plot(a.orbit[sel, 0], a.orbit[sel, 1], "o", mfc="none", ms=5,
                color="g" if a.stable else "r", label=f"orbit {k} ({a.source})")
    ax.plot(sim.initial[0], sim.initial[1], "ko", ms=6, label="initial")
    away = sim.drive < 0.95  # the velocity blows up at contact: keep the scale readable
    if np.any(away):
        vmax = 1.25 * float(np.max(np.abs(sim.drive_velocity[away])))
        ax.set_ylim(-vmax, vmax)
    ax.set_xlabel("w_c")
    ax.set_ylabel("dw_c/dt̂")
    ax.legend(fontsize=6)
    ax.grid(alpha=0.2)
    axs[1].plot(cyc, sim.drive, "b-", lw=0.3)
    axs[1].set_ylabel("w_c [gap fraction]")
    axs[2].plot(cyc, sim.sense, "m-", lw=0.3)
    axs[2].set_ylabel("v_c [gap fraction]")
    for a in axs[1:]:
        a.set_xlabel("forcing cycles")
        a.grid(alpha=0.2)
    if sim.outcome == "contact":
        axs[1].axhline(1.0, color="r", lw=0.8)
        axs[1].annotate(f"pull-in, cycle {sim.pull_in_cycle}", (cyc[-1], 1.0),
                        xytext=(-110, -14), textcoords="offset points", color="r", fontsize=8)
    axs[1].set_title(title, fontsize=9)


def _default_title(sim: SimulationResult) -> str:
    ic = ", ".join(f"{v:.4g}" for v in sim.initial)
    return (f"V_AC = {sim.vac_v:.4g} V, σ = {sim.sigma_hz:g} Hz, (w_c, ẇ_c, v_c, v̇_c)(0) = "
            f"({ic}): {sim.outcome}")


def time_history(sim: SimulationResult, title: str | None = None,
                 last_cycles: int = 5) -> Figure:
    """Phase plane with the final orbit and the attractors (○), and w_c(t), v_c(t) histories.

    Thesis Figs. 5.11-5.16 kind: (a) drive phase plane, the last ``last_cycles`` periods solid,
    the initial condition ●; (b) w_c vs forcing cycles; (c) v_c vs forcing cycles.

    Parameters
    ----------
    sim : SimulationResult
        The simulation (:func:`beamgyro.dynamics.simulate`).
    title : str, optional
        Title of the figure.
    last_cycles : int, optional
        Forcing periods drawn solid at the end of the phase plane.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    return time_histories([sim], [title] if title else None, last_cycles)


def time_histories(sims: Sequence[SimulationResult], titles: Sequence[str] | None = None,
                   last_cycles: int = 5) -> Figure:
    """One row of :func:`time_history` panels per simulation (e.g. Figs. 5.12 + 5.13).

    Parameters
    ----------
    sims : sequence of SimulationResult
        The simulations, one row each.
    titles : sequence of str, optional
        One title per simulation.
    last_cycles : int, optional
        Forcing periods drawn solid at the end of each phase plane.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, axs = plt.subplots(len(sims), 3, figsize=(13.0, 3.5 * len(sims)), squeeze=False)
    for k, sim in enumerate(sims):
        _history_row(axs[k], sim, last_cycles,
                     titles[k] if titles is not None else _default_title(sim))
    fig.tight_layout()
    return fig
