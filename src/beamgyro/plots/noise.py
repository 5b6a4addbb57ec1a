"""Figures of the mechanical-thermal noise analysis (Figs. 6.1-6.3 kinds, Allan deviation)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["allan_deviation", "frequency_response_comparison", "mtn_vs_vac"]


def mtn_vs_vac(curves: Mapping[str, object], convention: str = "physical") -> Figure:
    """MTNΩ vs V_AC, one panel per operating point (Fig. 6.2 / 6.3 kind).

    ``curves`` maps a panel title to a :class:`beamgyro.noise.MTNCurve`. Solid line: nonlinear
    slow flow; circles: linear analysis (as in the thesis). ``convention`` "physical" or
    "thesis" selects which values are drawn.

    Parameters
    ----------
    curves : mapping of str to MTNCurve
        Panel title to curve (:func:`beamgyro.noise.mtn_vs_vac`).
    convention : {"physical", "thesis"}, optional
        Which values are drawn.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    k = len(curves)
    fig, axs = plt.subplots(1, k, figsize=(4.4 * k, 3.8), squeeze=False)
    for ax, (title, c) in zip(axs[0], curves.items(), strict=True):
        lin = c.linear_deg_s if convention == "physical" else c.linear_thesis_deg_s
        nl = c.nonlinear_deg_s if convention == "physical" else c.nonlinear_thesis_deg_s
        if np.any(np.isfinite(nl)):
            ax.plot(c.vac_v, nl, "-", color="C0", label="nonlinear (slow flow)")
        ax.plot(c.vac_v, lin, "o", mfc="none", color="C3", label="linear (eq. 6.16)")
        if math.isfinite(c.vac_single_valued_max_v):
            ax.axvline(c.vac_single_valued_max_v, ls=":", color="0.4", lw=1,
                       label="onset of multi-valuedness")
        ax.set_yscale("log")
        ax.set_xlabel("V_AC [V]")
        ax.set_ylabel(f"MTNΩ [°/s] ({convention} convention)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def allan_deviation(sims: object | Sequence[object]) -> Figure:
    """Allan deviation of simulated rate records with the analytic white-noise line.

    ``sims``: one or several :class:`beamgyro.noise.NoiseSimulationResult`. Error bars are the
    1-σ errors σ/√n of :func:`beamgyro.noise.allan.overlapping_adev`; the square marks the
    ARW read-out with its confidence interval; dashed: the analytic white level N/√τ of the
    model simulated (linear analysis, or the full ROM linearised about its periodic orbit),
    dotted: the same seen through the sense resonator's envelope response.

    Parameters
    ----------
    sims : NoiseSimulationResult or sequence of them
        The simulated records (:func:`beamgyro.noise.simulate_noise`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    from beamgyro.noise.allan import envelope_shape

    if not isinstance(sims, Sequence):
        sims = [sims]
    fig, ax = plt.subplots(figsize=(6.0, 4.4))
    for i, s in enumerate(sims):
        a = s.allan
        color = f"C{i}"
        if a.tau_s.size == 0:
            continue
        ax.errorbar(a.tau_s, a.adev_deg_s, yerr=a.adev_err_deg_s, fmt="o-", ms=3, lw=1,
                    color=color, label=f"simulated ({s.model}, {s.duration_s:.3g} s, "
                    f"seed {s.seed})")
        tau = np.geomspace(a.tau_s[0], a.tau_s[-1], 100)
        n_an = s.arw_analytic_deg_per_sqrt_h / 60.0
        ax.loglog(tau, n_an / np.sqrt(tau), "--", color=color, lw=1,
                  label=f"analytic ARW {s.arw_analytic_deg_per_sqrt_h:.3g} °/√h "
                  f"({s.analytic_model})")
        shape = np.array([envelope_shape(t, s.sense_time_constant_s) for t in tau])
        ax.loglog(tau, n_an * np.sqrt(shape / tau), ":", color=color, lw=1)
        if math.isfinite(a.arw_deg_per_sqrt_h):
            t0 = a.tau_arw_s
            y = a.arw_deg_per_sqrt_h / 60.0 / math.sqrt(t0)
            lo, hi = (v / 60.0 / math.sqrt(t0) for v in a.ci)
            ax.errorbar([t0], [y], yerr=[[y - lo], [hi - y]], fmt="s", color="k", ms=5,
                        capsize=3, label=f"ARW {a.arw_deg_per_sqrt_h:.3g} °/√h "
                        f"[{a.ci[0]:.3g}, {a.ci[1]:.3g}] ({100 * a.ci_level:.0f} %)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time τ [s]")
    ax.set_ylabel("Allan deviation σ(τ) [°/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def frequency_response_comparison(panels: Mapping[str, tuple[object, object]]) -> Figure:
    """Perturbation (circles) vs shooting (line) frequency-responses (Fig. 6.1 kind).

    ``panels`` maps a title to (perturbation ResponseResult, shooting ResponseResult); either
    may be None. Drive amplitude (max of w_c) vs σ; unstable points dashed / open.

    Parameters
    ----------
    panels : mapping of str to tuple
        Title to (perturbation result, shooting result); either may be None.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    k = len(panels)
    cols = min(3, k)
    rows = int(math.ceil(k / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.6 * rows), squeeze=False)
    for ax, (title, (pert, shoot)) in zip(axs.ravel(), panels.items(), strict=False):
        if shoot is not None:
            for b in shoot.branches:
                st = np.asarray(b.stable, bool)
                y = np.where(st, b.drive_amplitude, np.nan)
                yu = np.where(~st, b.drive_amplitude, np.nan)
                ax.plot(b.parameter, y, "-", color="C0", lw=1.2)
                ax.plot(b.parameter, yu, "--", color="C0", lw=1.0)
        if pert is not None:
            for b in pert.branches:
                st = np.asarray(b.stable, bool)
                idx = np.arange(len(b.parameter))[:: max(1, len(b.parameter) // 40)]
                ax.plot(np.asarray(b.parameter)[idx], np.asarray(b.drive_amplitude)[idx], "o",
                        mfc="none", ms=4, color="C3")
                del st
        ax.set_xlabel("σ [Hz]")
        ax.set_ylabel("max w_c [gap]")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axs.ravel()[k:]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig
