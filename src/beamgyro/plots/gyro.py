"""Figures of the gyroscope in operation: a closed-loop run, a rate step, the datasheet curves."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["datasheet_curves", "gyro_run", "rate_response"]


def gyro_run(run: object) -> Figure:
    """Start-up and operation of a closed-loop run: AGC, PLL, and the rate in and out.

    Parameters
    ----------
    run : GyroRun
        A closed-loop run (:func:`beamgyro.gyro.simulate_gyro`).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels over time [s], the lock time marked: the drive amplitude [gaps] with
        its set-point and V_AC [V] (AGC); the NCO frequency minus the linear drive frequency
        [Hz] and the phase error [rad] (PLL); the input rate and (not for FM) the rate and
        quadrature estimates [°/s].
    """
    t = run.time_s
    kappa = run.plant_summary["kappa_s"]
    fig, axs = plt.subplots(3, 1, figsize=(6.4, 7.2), sharex=True)
    ax = axs[0]
    ax.plot(t, run.channel("drive_amplitude"), color="C0", label="drive amplitude |z_d|")
    ax.axhline(run.options.drive_amplitude, ls=":", color="C0", lw=1, label="set-point")
    ax.set_ylabel("w_c amplitude [gap]")
    ax2 = ax.twinx()
    ax2.plot(t, run.channel("vac_v"), color="C1", lw=1, label="V_AC")
    ax2.set_ylabel("V_AC [V]", color="C1")
    ax.legend(fontsize=7, loc="lower right")
    lock = run.figures.get("lock_time_s")
    ax = axs[1]
    f = run.channel("drive_omega_hat") / (2 * math.pi * kappa)
    ax.plot(t, f - run.plant_summary["drive_frequency_hz"], color="C2")
    ax.set_ylabel("f_NCO − f_q [Hz]")
    ax3 = ax.twinx()
    ax3.plot(t, run.channel("phase_error_rad"), color="C3", lw=0.8)
    ax3.set_ylabel("phase error [rad]", color="C3")
    ax = axs[2]
    ax.plot(t, run.channel("rate_true_deg_s"), color="0.4", ls="--", label="input")
    if run.options.readout != "fm":
        ax.plot(t, run.channel("rate_deg_s"), color="C0", label="rate estimate")
        ax.plot(t, run.channel("quadrature_deg_s"), color="C4", lw=0.8, label="quadrature")
    ax.set_ylabel("rate [°/s]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7)
    for a in axs:
        a.grid(alpha=0.3)
        if lock is not None and math.isfinite(lock):
            a.axvline(lock, color="0.6", lw=0.8, ls=":")
    if lock is not None and math.isfinite(lock):
        axs[0].annotate(f"lock {lock:.3g} s", (lock, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(3, -9), textcoords="offset points", fontsize=7, color="0.35")
    axs[0].set_title(f"{run.options.readout} readout, {run.options.fidelity} model", fontsize=9)
    fig.tight_layout()
    return fig


def rate_response(runs: dict) -> Figure:
    """Rate-step (or any input) responses of several runs, after lock: ``{label: GyroRun}``.

    Parameters
    ----------
    runs : dict of str to GyroRun
        The runs by legend label (the input rate is drawn from the first).

    Returns
    -------
    matplotlib.figure.Figure
        The input rate and each run's rate estimate [°/s] over time [s].
    """
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for i, (label, run) in enumerate(runs.items()):
        t = run.time_s
        if i == 0:
            ax.plot(t, run.channel("rate_true_deg_s"), color="0.4", ls="--", label="input")
        ax.plot(t, run.channel("rate_deg_s"), color=f"C{i}", label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rate [°/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def datasheet_curves(ds: object) -> Figure:
    """Scale-factor residuals, rate frequency response and Allan deviation of a datasheet.

    Parameters
    ----------
    ds : Datasheet
        A measured datasheet (:func:`beamgyro.gyro.characterize.datasheet`).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: the residuals of the scale-factor fit [ppm of full scale] over the
        rate [°/s]; the normalised rate gain [dB] over the rate frequency [Hz] with the
        −3 dB bandwidth; the zero-rate Allan deviation [°/h] over τ [s] with the ARW line.
    """
    fig, axs = plt.subplots(1, 3, figsize=(12.0, 3.6))
    r, y = ds.sf_rates_deg_s, ds.sf_outputs
    fit = np.polyfit(r, y, 1)
    axs[0].plot(r, (y - np.polyval(fit, r)) / (abs(fit[0]) * max(np.max(np.abs(r)), 1e-30))
                * 1e6, "o-")
    axs[0].set_xlabel("rate [°/s]")
    axs[0].set_ylabel("residual [ppm of full scale]")
    axs[0].set_title("scale-factor nonlinearity", fontsize=9)
    axs[1].semilogx(ds.bw_frequencies_hz, 20 * np.log10(ds.bw_gain), "o-")
    axs[1].axhline(-3.0, color="0.5", ls=":")
    bw = ds.figures.get("bandwidth_hz")
    if bw is not None and math.isfinite(bw):
        axs[1].axvline(bw, color="C3", ls="--", lw=1, label=f"−3 dB: {bw:.3g} Hz")
        axs[1].legend(fontsize=7)
    axs[1].set_xlabel("rate frequency [Hz]")
    axs[1].set_ylabel("gain [dB]")
    axs[1].set_title("rate bandwidth", fontsize=9)
    if ds.allan_tau_s.size:
        axs[2].loglog(ds.allan_tau_s, ds.allan_adev_deg_s * 3600.0, "o-", ms=3)
        n = ds.figures["arw_deg_per_sqrt_h"] / 60.0
        axs[2].loglog(ds.allan_tau_s, n / np.sqrt(ds.allan_tau_s) * 3600.0, "--", color="0.5",
                      label="ARW line")
        axs[2].legend(fontsize=7)
    axs[2].set_xlabel("τ [s]")
    axs[2].set_ylabel("Allan deviation [°/h]")
    axs[2].set_title("zero-rate Allan deviation", fontsize=9)
    for a in axs:
        a.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig
