"""Figures of the rotating-frame analysis (Figs. 3.4-3.8 kinds)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from beamgyro.plots.statics import MARKERS
from beamgyro.rotating import FrequencySweep

__all__ = ["instability_band_plot", "modal_frequencies_vs_rate", "split_vs_rate"]


def _rate_panels(panels: Mapping[str, Mapping[str, FrequencySweep]], ylabel: str,
                 draw: Callable[[Axes, FrequencySweep, str, str], None]) -> Figure:
    """One panel per family, one curve set per sweep, rate on the x axis."""
    fig, axs = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.0), squeeze=False)
    for ax, (title, sweeps) in zip(axs[0], panels.items(), strict=True):
        for k, (label, sw) in enumerate(sweeps.items()):
            draw(ax, sw, label, MARKERS[k % 6])
        ax.set_xlabel("rotation rate [°/s]")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def modal_frequencies_vs_rate(panels: Mapping[str, Mapping[str, FrequencySweep]]) -> Figure:
    """Lower/upper modal frequencies vs rate; one panel per family (Fig. 3.4 / 3.7 kind).

    Parameters
    ----------
    panels : mapping
        Panel title to ``{label: FrequencySweep}``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """

    def draw(ax: Axes, sw: FrequencySweep, label: str, marker: str) -> None:
        line, = ax.plot(sw.rate_deg_s, sw.lower_hz / 1e3, "-", marker=marker, markevery=10,
                        ms=4, label=label)
        ax.plot(sw.rate_deg_s, sw.upper_hz / 1e3, "--", marker=marker, markevery=10, ms=4,
                color=line.get_color())

    return _rate_panels(panels, "modal frequency [kHz] (solid lower, dashed upper)", draw)


def split_vs_rate(panels: Mapping[str, Mapping[str, FrequencySweep]]) -> Figure:
    """Modal frequency split vs rate (Fig. 3.6 / 3.8 kind).

    Parameters
    ----------
    panels : mapping
        Panel title to ``{label: FrequencySweep}``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """

    def draw(ax: Axes, sw: FrequencySweep, label: str, marker: str) -> None:
        ax.plot(sw.rate_deg_s, sw.split_hz, "-", marker=marker, markevery=10, ms=4, label=label)

    return _rate_panels(panels, "split λ₂ − λ₁ [Hz]", draw)


def instability_band_plot(sweep: FrequencySweep, band: tuple[float | None, float | None]
                          ) -> Figure:
    """Eigenvalues through the rotation-rate instability band (Fig. 3.5 kind).

    Parameters
    ----------
    sweep : FrequencySweep
        Frequencies over a rate range crossing the band
        (:func:`beamgyro.rotating.frequency_sweep`).
    band : tuple of float or None
        Lower and upper rate of the band [deg/s] (None: no band).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.4, 4.0))
    a1.plot(sweep.rate_deg_s / 1e6, sweep.lower_hz / 1e3, label="lower")
    a1.plot(sweep.rate_deg_s / 1e6, sweep.upper_hz / 1e3, label="upper")
    a1.set_xlabel("rotation rate [10⁶ °/s]")
    a1.set_ylabel("modal frequency [kHz]")
    a1.legend(fontsize=8)
    a2.plot(sweep.rate_deg_s / 1e6, sweep.max_real, color="C3")
    a2.set_xlabel("rotation rate [10⁶ °/s]")
    a2.set_ylabel("largest real part of the eigenvalues (nondim.)")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        for b in band:
            if b is not None:
                ax.axvline(b / 1e6, ls=":", color="k", lw=0.8)
    fig.tight_layout()
    return fig
