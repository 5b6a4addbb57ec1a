"""Figures of the multiple-scales analysis: effective nonlinearity vs DC voltage (Fig. 4.1)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from beamgyro.perturbation.nonlinearity import NonlinearityCurve

__all__ = ["effective_nonlinearity_vs_dc"]


def effective_nonlinearity_vs_dc(curve: NonlinearityCurve, operating_dc: float | None = None
                                 ) -> Figure:
    """Effective nonlinearity τ (eq. 4.52) and κ_gap = τ/(γ²ω_q²) vs drive DC (Fig. 4.1).

    Both are negative (softening) and diverge at the static pull-in voltage, where ω_q → 0.
    ``operating_dc`` marks a voltage (e.g. the thesis' 10.731 V).

    Parameters
    ----------
    curve : NonlinearityCurve
        From :func:`beamgyro.perturbation.effective_nonlinearity_curve`.
    operating_dc : float, optional
        A DC voltage [V] to mark (e.g. the thesis' 10.731 V).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, axs = plt.subplots(1, 2, figsize=(10.5, 4.0))
    axs[0].plot(curve.voltage_v, curve.tau, "-", color="C0")
    axs[0].set_ylabel("τ (eq. 4.52, modal coordinate q) [-]")
    axs[0].set_yscale("symlog", linthresh=max(1e-3, float(np.nanmin(np.abs(curve.tau)))))
    axs[1].plot(curve.voltage_v, curve.kappa_gap, "-", color="C1")
    axs[1].set_ylabel("κ_gap = τ/(γ² ω_q²): ω_NL/ω_q − 1 per (a_w)²")
    axs[1].set_yscale("symlog", linthresh=max(1e-3, float(np.nanmin(np.abs(curve.kappa_gap)))))
    for ax in axs:
        ax.axvline(curve.pull_in_v, color="red", lw=0.8, ls=":",
                   label=f"pull-in {curve.pull_in_v:.4g} V")
        if operating_dc is not None:
            ax.axvline(operating_dc, color="k", lw=0.8, ls="--", label=f"{operating_dc:g} V")
        ax.set_xlabel("drive DC voltage V_w [V]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axs[0].set_title("effective nonlinearity (softening < 0)")
    axs[1].set_title("normalisation-free backbone coefficient")
    fig.tight_layout()
    return fig
