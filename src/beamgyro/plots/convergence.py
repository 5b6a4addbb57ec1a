"""Figures of the multi-mode Galerkin capability (convergence with the number of modes)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from beamgyro.statics.convergence import GalerkinConvergence

__all__ = ["galerkin_convergence"]


def galerkin_convergence(conv: GalerkinConvergence) -> Figure:
    """Relative error of the N-mode static pull-in and DC-loaded f₁ vs N (log scale).

    Both axes (all errors are positive: the Galerkin values converge from above).

    Parameters
    ----------
    conv : GalerkinConvergence
        A :func:`~beamgyro.statics.convergence.galerkin_convergence` result.

    Returns
    -------
    Figure
        Two panels (pull-in, f₁), one line per axis; zero errors are not drawn.
    """
    fig, axs = plt.subplots(1, 2, figsize=(10.0, 3.8))
    for ax, (quantity, title) in zip(axs, (("pull_in_v", "static pull-in V_PI"),
                                           ("frequency_hz", "DC-loaded f₁")), strict=True):
        for axis, marker in (("drive", "o"), ("sense", "s")):
            err = np.abs(conv.relative_error(quantity, axis))
            err = np.where(err > 0, err, np.nan)
            ax.semilogy(conv.n_modes, err, marker=marker, label=axis)
        ax.set_xlabel("assumed modes per axis N")
        ax.set_ylabel("(N-mode − exact) / exact")
        ax.set_xticks(conv.n_modes)
        ax.set_title(title)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
