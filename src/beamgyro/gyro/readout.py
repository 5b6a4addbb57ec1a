"""Sense readouts of the gyroscope in operation: calibration, electronics set-up, estimates.

Three readouts share the drive loop (PLL + AGC, :mod:`beamgyro.gyro.loops`):

``am``
    open-loop amplitude modulation: the sense body-centre deflection is synchronously
    demodulated against the drive NCO into z_s = I − iQ and divided by the demodulated drive
    z_d (a ratiometric readout); the ratio over its calibration r̃ (the linear 2-DOF Coriolis
    response per °/s, :meth:`~beamgyro.gyro.plant.GyroPlant.sense_ratio_per_deg_s`) gives the
    rate (real part, the in-phase channel) and the quadrature (imaginary part), both through
    a first-order low-pass.
``rebalance``
    force-to-rebalance: a complex PI loop drives the sense electrode with Re(ũ e^{iθ}) so
    that z_s → 0; the rate is read from the feedback, Re(ũ/z_d · b) with b = −P₀/r̃ (which
    does not depend on the sense receptance: −b_s γ/(−iω G_pq Ω̂₁)); with
    ``quadrature_nulling`` off only the Coriolis-phase component of z_s is nulled.
``fm``
    frequency-split sensing (thesis §3.3.4) in the time domain. The two rotating-frame modes
    of a matched gyroscope are the forward and backward whirls u = w + iv ∝ e^{±iωt}; two
    PLL + AGC loops keep one each at its resonance: the forward one with the drive-electrode
    voltage V₁ cos θ₁ plus κ_s V₁ sin θ₁ on the sense electrode (κ_s equalises the body-centre
    generalized forces in the whirl coordinates (q, p√(m_p/m_q)), where the Coriolis coupling
    is symmetric), detecting (z_w + iρ z_v)/2 demodulated at θ₁ (ρ = γ√(m_p/m_q)/χ); the
    backward one with V₂ cos θ₂ and −κ_s V₂ sin θ₂, detecting (z_w − iρ z_v)/2 at θ₂ (the
    other whirl appears at 2ω and is removed by the demodulation). The two NCO frequencies
    track the two modal frequencies and the rate follows from their split with the FM calibration of
    :mod:`beamgyro.rotating` (``rate_from_split``); its sign from which whirl is faster
    (ω_b − ω_f = −Ω̂ G_qp/m). ``fm_modes="axes"`` (split operation, mismatch ≫ Coriolis
    split): a PLL + AGC per axis, each through its own electrode; the split is even in Ω there
    (abs(Ω) is read).

:func:`electronics_setup` fills the compiled electronics' configuration and initial state
(:mod:`beamgyro.gyro.electronics`); :func:`estimates` reduces a record to the run's figures.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from beamgyro.gyro import electronics as kn
from beamgyro.gyro.loops import LoopDesign, LoopOptions

__all__ = ["READOUTS", "Readout", "electronics_setup", "estimates", "fm_rate_table"]

Readout = Literal["am", "rebalance", "fm"]
READOUTS = ("am", "rebalance", "fm")
_MODE = {"am": kn.AM, "rebalance": kn.REBALANCE, "fm": kn.FM}


def electronics_setup(plant: Any, design: LoopDesign, options: LoopOptions, readout: str,
                      drive_amplitude: float) -> tuple[np.ndarray, np.ndarray]:
    """The compiled electronics' configuration and initial state for one readout.

    The drive NCO starts at the linear drive frequency (FM: the two NCOs offset by
    ``options.fm_offset`` drive half-bandwidths about the mean linear frequency, or at the
    drive and sense frequencies with ``fm_modes="axes"``), V_AC = 0, every integrator zero.

    Parameters
    ----------
    plant : GyroPlant
        The plant (:func:`~beamgyro.gyro.plant.gyro_plant`): frequencies, time constants and
        the calibrations r̃ and P₀ at the set-point's backbone frequency.
    design : LoopDesign
        PI gains and output limits (:func:`~beamgyro.gyro.loops.design_loops`).
    options : LoopOptions
        Gate, quadrature nulling, low-pass, FM offset and FM modes.
    readout : {"am", "rebalance", "fm"}
        The sense readout (module doc).
    drive_amplitude : float
        AGC set-point of the drive amplitude [gaps].

    Returns
    -------
    cfg : ndarray, shape (N_CFG,)
        Configuration vector of :mod:`beamgyro.gyro.electronics`.
    st : ndarray, shape (N_STATE,)
        Initial electronics state.
    """
    cfg = np.zeros(kn.N_CFG)
    st = np.zeros(kn.N_STATE)
    cfg[kn.C_MODE] = _MODE[readout]
    cfg[kn.C_GATE] = options.gate
    cfg[kn.C_QNULL] = 1.0 if options.quadrature_nulling else 0.0
    cfg[kn.C_LP] = options.lowpass / plant.tau_sense
    cfg[kn.C_DEG] = plant.deg
    omega = plant.backbone_omega(drive_amplitude)
    off = options.fm_offset / plant.tau_drive if readout == "fm" else 0.0
    od = kn.C_OSC_D
    cfg[od:od + 7] = (plant.omega_drive - off, design.pll_kp, design.pll_ki, design.agc_kp,
                      design.agc_ki, drive_amplitude, design.vac_max_v)
    st[kn.S_OSC_D] = plant.omega_drive - off
    ref = plant.sense_ratio_per_deg_s(omega)
    p0 = plant.sense_gain(omega)
    fb = -p0 / ref
    cfg[kn.C_REF:kn.C_REF + 2] = (ref.real, ref.imag)
    cfg[kn.C_P0I:kn.C_P0I + 2] = ((1 / p0).real, (1 / p0).imag)
    cfg[kn.C_FB:kn.C_FB + 2] = (fb.real, fb.imag)
    cfg[kn.C_RKP], cfg[kn.C_RKI] = design.rebalance_kp, design.rebalance_ki
    cfg[kn.C_RKPI] = design.rebalance_kp_imag
    cfg[kn.C_UMAX] = design.sense_vac_max_v
    nd = plant.n_drive
    # whirl coordinates: circular in (q, p √(m_p/m_q)) (the Coriolis coupling symmetric)
    scale = math.sqrt(plant.mass[nd, nd] / plant.mass[0, 0])
    cfg[kn.C_RHO] = plant.gamma[0] * scale / plant.chi[0]
    cfg[kn.C_KS] = scale * plant.drive_force[0] / plant.sense_force[nd] if plant.sense_force[
        nd] != 0 else 0.0
    os_ = kn.C_OSC_S
    if readout == "fm" and options.fm_modes == "axes":  # split operation: one loop per axis
        cfg[kn.C_FMAX] = 1.0
        ts = plant.tau_sense
        gs = abs(plant.sense_gain(plant.omega_sense))
        w_pll, w_agc = design.pll_kp, design.agc_ki * plant.drive_gain(plant.omega_drive)
        cfg[os_:os_ + 7] = (plant.omega_sense + off, w_pll, w_pll / ts, w_agc * ts / gs,
                            w_agc / gs, drive_amplitude, design.sense_vac_max_v)
        cfg[od] = plant.omega_drive - off
        st[kn.S_OSC_D] = cfg[od]
        st[kn.S_OSC_S] = cfg[os_]
    elif readout == "fm":  # the backward whirl: the drive's loop gains, its own NCO
        cfg[os_:os_ + 7] = cfg[od:od + 7]
        cfg[os_] = 0.5 * (plant.omega_drive + plant.omega_sense) + off
        cfg[od] = 0.5 * (plant.omega_drive + plant.omega_sense) - off
        st[kn.S_OSC_D] = cfg[od]
        st[kn.S_OSC_S] = cfg[os_]
    return cfg, st


def fm_rate_table(rom: Any, rate_max_deg_s: float, points: int = 200
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The FM calibration split(Ω) on [0, rate_max] for converting a split record.

    The forward map of :func:`beamgyro.rotating.rate_from_split`
    (:func:`beamgyro.rotating.split_from_rate` at equally spaced rates); only the points where
    the split increases are kept, so the table can be inverted by interpolation.

    Parameters
    ----------
    rom : ReducedOrderModel
        The model at its operating point.
    rate_max_deg_s : float
        Largest rate of the table [°/s].
    points : int, optional
        Number of equally spaced rates from 0 to ``rate_max_deg_s``.

    Returns
    -------
    split : ndarray
        Frequency split of the two modes [Hz], increasing.
    rate : ndarray
        Rate abs(Ω) of each split [°/s].
    """
    from beamgyro.rotating import split_from_rate

    rates = np.linspace(0.0, rate_max_deg_s, points)
    splits = np.array([split_from_rate(rom, float(r)) for r in rates])
    keep = np.concatenate([[True], np.diff(splits) > 0])
    return splits[keep], rates[keep]


def _lock(rec: np.ndarray, aset: float, options: LoopOptions) -> tuple[bool, float]:
    ok = (np.abs(rec[:, 5]) < options.lock_phase_rad) & (
        np.abs(rec[:, 4] - aset) < options.lock_amplitude * aset)
    if rec.shape[0] == 0 or not ok[-1]:
        return False, math.nan
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return True, float(rec[0, 0])
    return True, float(rec[bad[-1] + 1, 0])


def estimates(plant: Any, rec: np.ndarray, readout: str, drive_amplitude: float,
              options: LoopOptions, window_s: float, rom: Any | None = None) -> dict[str, Any]:
    """The run's figures from its record (the last ``window_s`` seconds averaged).

    Parameters
    ----------
    plant : GyroPlant
        The plant the record was simulated with.
    rec : ndarray, shape (rows, N_REC)
        The record (:data:`~beamgyro.gyro.simulate.CHANNELS`, block means).
    readout : {"am", "rebalance", "fm"}
        The sense readout of the run.
    drive_amplitude : float
        AGC set-point of the drive amplitude [gaps] (the lock detector's reference).
    options : LoopOptions
        Lock tolerances and FM modes.
    window_s : float
        Length of the final window averaged [s] (at least the last row).
    rom : ReducedOrderModel, optional
        The model for the FM split-to-rate calibration (FM without it: the rate is NaN).

    Returns
    -------
    dict
        ``rate_estimate_deg_s`` (FM: from the split, signed by which whirl is faster),
        ``quadrature_deg_s`` (NaN for FM), ``true_rate_deg_s`` (the mean input) [°/s];
        ``drive_dynamic_amplitude`` [gaps], ``drive_frequency_hz`` (drive NCO) [Hz],
        ``vac_v`` [V]; ``locked`` (the lock tolerances hold at the end of the run) and
        ``lock_time_s`` (since when; NaN unlocked) [s]; ``sense_per_drive_per_deg_s`` (AM: measured
        abs(z_s)/abs(z_d) per °/s; otherwise the calibration abs(r̃)); ``split_hz`` (FM: sense
        minus drive NCO frequency) [Hz]; ``sense_phase_deg`` (AM: phase of the sense motion
        relative to the drive displacement) [°]. Every value NaN (``locked`` False) for an
        empty record.
    """
    nan = math.nan
    if rec.shape[0] == 0:
        return {"rate_estimate_deg_s": nan, "quadrature_deg_s": nan,
                "drive_dynamic_amplitude": nan, "drive_frequency_hz": nan, "locked": False,
                "lock_time_s": nan, "sense_per_drive_per_deg_s": nan, "split_hz": nan,
                "true_rate_deg_s": nan, "vac_v": nan, "sense_phase_deg": nan}
    t_end = rec[-1, 0]
    win = rec[:, 0] >= t_end - window_s
    if not win.any():
        win[-1] = True
    w = rec[win]
    locked, t_lock = _lock(rec, drive_amplitude, options)
    rate_true = float(np.mean(w[:, 1]))
    amp = float(np.mean(w[:, 4]))
    omega = float(np.mean(w[:, 6]))
    ref = plant.sense_ratio_per_deg_s(plant.backbone_omega(drive_amplitude))
    zs = complex(np.mean(w[:, 8]), np.mean(w[:, 9]))
    split = nan
    if readout == "fm":
        split = float(plant.hz(np.mean(w[:, 12]) - omega))
        rate = nan
        if rom is not None:
            from beamgyro.device import DeviceError
            from beamgyro.rotating import rate_from_split

            try:
                rate = rate_from_split(rom, abs(split))
            except DeviceError:  # below the zero-rate mismatch
                rate = 0.0
            if options.fm_modes == "whirl":  # the sign from which whirl is faster
                rate *= -math.copysign(1.0, split * plant.gyroscopic[0, plant.n_drive])
        quad = nan
        sens = abs(ref)
    else:
        rate = float(np.mean(w[:, 2]))
        quad = float(np.mean(w[:, 3]))
        sens = abs(zs) / amp / abs(rate_true) if readout == "am" and rate_true != 0 \
            else abs(ref)
    # phase of the sense motion relative to the drive displacement (z_d = −iA at lock)
    phase = math.degrees(np.angle(zs / -1j)) if readout == "am" and zs != 0 else nan
    return {"rate_estimate_deg_s": rate, "quadrature_deg_s": quad,
            "drive_dynamic_amplitude": amp, "drive_frequency_hz": float(plant.hz(omega)),
            "locked": bool(locked), "lock_time_s": t_lock, "sense_per_drive_per_deg_s": sens,
            "split_hz": split, "true_rate_deg_s": rate_true,
            "vac_v": float(np.mean(w[:, 7])), "sense_phase_deg": phase}
