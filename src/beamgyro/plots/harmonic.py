"""Harmonic-balance figures: backbone curves (over a frequency-response) and the convergence
of harmonic balance in the number of harmonics H.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["backbone_overlay", "harmonic_convergence"]


def backbone_overlay(backbones: Any, response: Any = None, device: Any = None,
                     reference_hz: float | None = None) -> Figure:
    """Backbone curve(s) of :func:`beamgyro.harmonic.backbone`, alone or over a response.

    Parameters
    ----------
    backbones : BackboneResult or sequence of BackboneResult
        One backbone or several (drive and/or sense).
    response : ResponseResult, sequence or mapping of str to ResponseResult, optional
        Frequency-response(s), as :func:`beamgyro.plots.response_curves` takes them; the
        backbones are drawn on its drive / sense panels
        of the dynamic amplitude (max − min)/2, at σ = f − f_q.
    device : Device, optional
        Passed to :func:`beamgyro.plots.response_curves` (limit lines).
    reference_hz : float, optional
        The effective drive frequency f_q [Hz] σ is measured from (with a response;
        default: each backbone's ``reference_hz``).

    Returns
    -------
    Figure
        The response panels with the backbones dotted, or (without a response) one panel
        per backbone: (max − min)/2 against the frequency [kHz].
    """
    bbs = [backbones] if not isinstance(backbones, Sequence) else list(backbones)
    if response is not None:
        from beamgyro.plots.response import response_curves

        fig = response_curves(response, device, dynamic=True)
        axs = fig.axes[:2]
        for bb in bbs:
            ax = axs[0 if bb.axis in ("drive", "") else 1]
            xl, yl = ax.get_xlim(), ax.get_ylim()
            ref = reference_hz if reference_hz is not None else bb.reference_hz
            ax.plot(np.asarray(bb.frequency_hz) - ref, bb.dynamic_amplitude, ":", color="k",
                    lw=1.6, label=f"{bb.axis or 'drive'} backbone (H = {bb.harmonics})")
            ax.set_xlim(*xl)
            ax.set_ylim(*yl)
            ax.legend(fontsize=7, loc="best")
        return fig
    fig, axs = plt.subplots(1, len(bbs), figsize=(5.2 * len(bbs), 4.0), squeeze=False)
    for ax, bb in zip(axs[0], bbs, strict=True):
        ax.plot(np.asarray(bb.frequency_hz) / 1e3, bb.dynamic_amplitude, "-", color="C0")
        ax.axvline(bb.linear_frequency_hz / 1e3, color="0.6", lw=0.8, ls="--",
                   label="linear (DC-loaded)")
        sym = "w_c" if bb.axis in ("drive", "") else "v_c"
        ax.set_xlabel("frequency [kHz]")
        ax.set_ylabel(f"(max − min)/2 of {sym} [gap fraction]")
        ax.set_title(f"{bb.axis or 'drive'} backbone (H = {bb.harmonics})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def harmonic_convergence(errors: Mapping[str, Mapping[int, float]]) -> Figure:
    """Error of harmonic balance against shooting vs H, one line per case (log scale).

    Parameters
    ----------
    errors : mapping of str to mapping of int to float
        ``{case label: {H: error}}`` (errors > 0, e.g. the largest difference of the drive
        amplitude [gap fraction]).

    Returns
    -------
    Figure
        The errors against H on a logarithmic axis.
    """
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    fig.subplots_adjust(left=0.16, right=0.97, bottom=0.13, top=0.92)  # (no tight_layout: slow)
    for label, tab in errors.items():
        hs = sorted(tab)
        ax.semilogy(hs, [max(tab[h], 1e-16) for h in hs], "o-", label=label)
    ax.set_xlabel("harmonics H")
    ax.set_ylabel("max |Δ max w_c| vs shooting [gap fraction]")
    ax.set_title("harmonic balance: convergence in H")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig
