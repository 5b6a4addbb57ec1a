"""Figures of the statics / modes capability (Figs. 3.1-3.3 kinds)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from beamgyro.statics import StaticCurve
from beamgyro.structure.modes import FrequencyCurve

__all__ = ["frequency_vs_dc", "static_deflection", "stationary_comparison"]

MARKERS = ("o", "s", "^", "D", "v", "x")


def static_deflection(curves: Mapping[str, Mapping[str, StaticCurve]]) -> Figure:
    """Static centre deflection vs DC voltage, stable (solid) and unstable (dashed) branches.

    ``curves[axis][label]`` (Fig. 3.1 kind); the contact limit is the dash-dotted line.

    Parameters
    ----------
    curves : mapping
        Axis to ``{label: StaticCurve}`` (:func:`beamgyro.statics.static_curve`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    axes_names = list(curves)
    fig, axs = plt.subplots(1, len(axes_names), figsize=(5.2 * len(axes_names), 4.0),
                            squeeze=False)
    for ax, axis in zip(axs[0], axes_names, strict=True):
        for k, (label, c) in enumerate(curves[axis].items()):
            line, = ax.plot(c.voltage_v, c.stable, "-", marker=MARKERS[k % 6], markevery=25,
                            ms=4, label=f"{label} (V_P = {c.pull_in_v:.4g} V)")
            ax.plot(c.voltage_v, c.unstable, "--", color=line.get_color())
            ax.axhline(c.contact.center_deflection, ls="-.", lw=0.8, color=line.get_color())
        ax.set_xlabel(f"{axis} DC voltage [V]")
        ax.set_ylabel(f"{'w_c' if axis == 'drive' else 'v_c'} [gap fraction]")
        ax.set_ylim(0, 1.02)
        ax.set_title(f"static deflection, {axis}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def frequency_vs_dc(curves: Mapping[str, Mapping[str, FrequencyCurve]]) -> Figure:
    """First natural frequency vs DC voltage up to pull-in, per axis and label (Fig. 3.2 kind).

    Parameters
    ----------
    curves : mapping
        Axis to ``{label: FrequencyCurve}`` (:func:`beamgyro.structure.modes.frequency_vs_dc`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    axes_names = list(curves)
    fig, axs = plt.subplots(1, len(axes_names), figsize=(5.2 * len(axes_names), 4.0),
                            squeeze=False)
    for ax, axis in zip(axs[0], axes_names, strict=True):
        for k, (label, c) in enumerate(curves[axis].items()):
            ax.plot(c.voltage_v, c.frequency_hz / 1e3, "-", marker=MARKERS[k % 6], markevery=8,
                    ms=4, label=label)
        ax.set_xlabel(f"{axis} DC voltage [V]")
        ax.set_ylabel("first natural frequency [kHz]")
        ax.set_title(f"{axis} frequency vs DC")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def stationary_comparison(
    exact: Mapping[float, StaticCurve], single_mode: Mapping[float, StaticCurve],
    axis: str = "drive",
) -> Figure:
    """Exact (filled) vs single-mode (open) stationary deflection for several rates (Fig. 3.3).

    Parameters
    ----------
    exact : mapping of float to StaticCurve
        Rate [deg/s] to the exact curve.
    single_mode : mapping of float to StaticCurve
        Rate [deg/s] to the single-mode curve.
    axis : {"drive", "sense"}, optional
        The axis.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    rates: Sequence[float] = list(exact)
    fig, axs = plt.subplots(1, len(rates), figsize=(3.6 * len(rates), 3.6), squeeze=False)
    for ax, rate in zip(axs[0], rates, strict=True):
        ce, cs = exact[rate], single_mode[rate]
        step = max(1, len(ce.voltage_v) // 25)
        ax.plot(ce.voltage_v[::step], ce.stable[::step], "o", color="k", ms=4, label="exact")
        ax.plot(ce.voltage_v[::step], ce.unstable[::step], "o", color="k", ms=4)
        ax.plot(cs.voltage_v[::step], cs.stable[::step], "o", mfc="none", color="C3", ms=7,
                label="single-mode")
        ax.plot(cs.voltage_v[::step], cs.unstable[::step], "o", mfc="none", color="C3", ms=7)
        ax.set_title(f"Ω = {rate:g} °/s", fontsize=9)
        ax.set_xlabel(f"{axis} DC voltage [V]")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axs[0][0].set_ylabel("centre deflection [gap fraction]")
    axs[0][0].legend(fontsize=7)
    fig.tight_layout()
    return fig
