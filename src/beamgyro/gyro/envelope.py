"""Envelope model of the gyroscope in operation: complex amplitudes in slow time.

With θ the drive NCO phase (θ̇ = ω) the modal coordinates are written
s = s₀ + Re(a e^{iθ}), ṡ = Re(iω a e^{iθ}) (the averaging constraint), a ∈ ℂⁿ slowly varying.
Substituting into the ROM linearised about the static equilibrium s₀,

    M s̈ + (C + Ω̂G) ṡ + (K + Ω̂²K₂) s + N = Re(f e^{iθ}) + thermal force,

and averaging over one carrier cycle (dropping ä and ω̇) gives the first-order slow flow

    (2iωM + C_e) ȧ = f − (K_e − ω²M + iωC_e) a − N(a) + F_n(t),

C_e = C + Ω̂G, K_e = K + Ω̂²K₂, f = b_d V_AC + b_s ũ (drive AC voltage in phase with cos θ;
sense-electrode voltage Re(ũ e^{iθ})). N(a) is the drive's averaged nonlinearity expressed by
its backbone (multiple scales,
:func:`beamgyro.perturbation.nonlinearity.effective_nonlinearity`):
N_q = ((1 + κA²)² − 1) K_qq a_q with A = abs(γ a_q), so that the free drive oscillates at
ω_q(1 + κA²). The diagonal detuning k_ii − ω²m_ii is taken as 2ωm_ii(√(k_ii/m_ii) − ω):
the same to first order in Δ = ω_i − ω, but exact for a mode far from the carrier, which
first-order averaging alone misplaces by Δ²/(2ω) (0.26 Hz at Δ = 102 Hz). The thermal force of
one-sided PSD 4θC (fluctuation-dissipation, as in
:mod:`beamgyro.noise`) enters as the complex envelope F_n = F_r + iF_i with independent white
parts of intensity 4θC each (2f cos θ, −2f sin θ averaged). The drive and sense demodulators
read z_d = γ·a_q, z_s = χ·a_p directly; the electronics (:mod:`beamgyro.gyro.kernels`) are
the same as in the carrier-resolved model, sampled every envelope step.

Electronics noise: the pick-off's white voltage noise e_n [V/√Hz] over its gain g [V/gap]
is an input-referred deflection noise S_n = (e_n/g)² [gap²/Hz]; demodulated, each of I and
Q has one-sided PSD 2 S_n (variance S_n/Δt per sample of Δt) plus a 1/f part 2 S_n f_c/f
(corner f_c), generated as a sum of Ornstein-Uhlenbeck processes two per decade
(σ_k² = 2 S_n f_c ln r, r the pole ratio, gives Σ S_k(f) ≈ 2 S_n f_c/f).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..interrupt import check, deferred, next_chunk
from . import kernels as kn

__all__ = ["envelope_step_s", "run_envelope_model"]


def envelope_step_s(plant: Any, options: Any) -> float:
    """Envelope step [s]: the option, else an eighth of the shortest of the mode time
    constants, the inverse mismatch and Coriolis split (at the input's peak rate). The loops
    are sampled at this step too (their crossovers are below 1/τ, so ω_c Δt ≤ 1/8 for the
    default bandwidths; the rebalance loop, whose sampling delay would otherwise widen its
    bandwidth by several per cent, gets ω_c Δt ≤ 1/24); the output filter is exact for a
    held input."""
    if options.envelope_dt_s is not None:
        return float(options.envelope_dt_s)
    taus = [plant.tau_drive, plant.tau_sense]
    nd = plant.n_drive
    split = abs(options.rate_input.peak_deg_s() * plant.deg * plant.gyroscopic[nd, 0]) / (
        2.0 * plant.mass[nd, nd])
    mism = abs(plant.omega_drive - plant.omega_sense) + split
    if mism > 0:
        taus.append(1.0 / mism)
    if options.readout == "rebalance":  # the sampled rebalance loop: ω_c Δt ≤ 1/24
        taus.append(plant.tau_sense / (3.0 * options.loops.rebalance_bandwidth))
    return min(taus) / 8.0 * plant.kappa


class _Flicker:
    """1/f noise of two channels as a sum of OU processes (module doc), carried over chunks."""

    def __init__(self, s_n: float, corner_hz: float, dt_s: float, duration_s: float,
                 rng: np.random.Generator) -> None:
        self.rng = rng
        f_lo = 0.1 / max(duration_s, dt_s)
        f_hi = min(0.5 / dt_s, max(10.0 * corner_hz, 10.0 * f_lo))
        ratio = math.sqrt(10.0)
        n = max(1, int(math.ceil(math.log(f_hi / f_lo) / math.log(ratio))))
        self.f = f_lo * ratio ** np.arange(n)
        sigma2 = 2.0 * s_n * corner_hz * math.log(ratio)
        self.decay = np.exp(-2 * math.pi * self.f * dt_s)
        self.kick = math.sqrt(sigma2) * np.sqrt(1 - self.decay**2)
        self.state = math.sqrt(sigma2) * rng.standard_normal((n, 2))

    def draw(self, steps: int) -> np.ndarray:
        from scipy.signal import lfilter

        out = np.zeros((steps, 2))
        for k in range(self.f.size):
            xi = self.rng.standard_normal((steps, 2)) * self.kick[k]
            for c in range(2):
                y, zf = lfilter([1.0], [1.0, -self.decay[k]], xi[:, c],
                                zi=[self.decay[k] * self.state[k, c]])
                self.state[k, c] = y[-1]
                out[:, c] += y
        return out


def run_envelope_model(plant: Any, cfg: np.ndarray, st: np.ndarray, rate: Any, options: Any,
                       progress: Callable[[float, float], object] | None
                       ) -> tuple[np.ndarray, float, str]:
    """Integrate the envelope closed loop for ``options.duration_s`` (module doc).

    Returns (record, time reached [s], outcome)."""
    from ..numerics import status as istatus
    from .simulate import record_every

    n = plant.mass.shape[0]
    nd = plant.n_drive
    dt_s = envelope_step_s(plant, options)
    dt = dt_s / plant.kappa
    total = int(math.ceil(options.duration_s / dt_s))
    every = record_every(1.0 / dt_s, options.record_rate_hz)
    rng = np.random.default_rng(options.seed)
    sig_th = np.zeros(n)
    noisy_th = options.temperature_k is not None
    if noisy_th:
        from ..noise.linear import thermal_energy

        theta = np.asarray(thermal_energy(plant.rom, options.temperature_k), float)
        sig_th = np.sqrt(4.0 * theta * np.diag(plant.damping) * dt)
    gain = (options.pickoff_gain_v_per_gap if options.pickoff_gain_v_per_gap is not None
            else max(plant.rom.sense_dc, 1e-12))
    s_n = (options.readout_noise_v_per_sqrt_hz / gain) ** 2
    white = math.sqrt(s_n / dt_s)
    flicker = (_Flicker(s_n, options.readout_noise_corner_hz, dt_s, options.duration_s, rng)
               if s_n > 0 and options.readout_noise_corner_hz > 0 else None)
    a = np.zeros(n, dtype=np.complex128)
    acc = np.zeros(kn.N_REC + 1)
    acc[kn.N_REC - 1] = -np.inf
    chi = np.ascontiguousarray(plant.chi)
    gam = np.ascontiguousarray(plant.gamma)
    t_hat, done, status = 0.0, 0, "ok"
    rows: list[np.ndarray] = []
    chunk = 4096
    empty2 = np.zeros((0, 2 * n))
    empty_e = np.zeros((0, 2))
    try:
        with deferred():
            while done < total:
                check()
                nc = min(chunk, total - done)
                thermal = rng.standard_normal((nc, 2 * n)) if noisy_th else empty2
                if s_n > 0:
                    elec = white * rng.standard_normal((nc, 2))
                    if flicker is not None:
                        elec += flicker.draw(nc)
                else:
                    elec = empty_e
                rec = np.zeros((nc // every + 2, kn.N_REC))
                t1 = time.perf_counter()
                code, t_hat, got, nr = kn.run_envelope(
                    a, plant.mass, plant.damping, plant.stiffness, plant.gyroscopic,
                    plant.rate_stiffness2, plant.drive_force, plant.sense_force, gam, chi, nd,
                    plant.backbone, sig_th, st, cfg, t_hat, nc, dt, plant.kappa, rate.code,
                    rate.param_array, rate.table_t, rate.table_rate, every, rec, acc, thermal,
                    elec, plant.w0)
                rows.append(rec[:nr].copy())
                done += got
                if code != istatus.OK:
                    status = "non-finite"
                    break
                chunk = next_chunk(nc, time.perf_counter() - t1, lo=256, hi=1 << 20)
                if progress is not None:
                    progress(min(done * dt_s, options.duration_s), options.duration_s)
            check()
    except KeyboardInterrupt:
        status = "interrupted"
    rec = np.concatenate(rows) if rows else np.zeros((0, kn.N_REC))
    if status == "ok" and rec.shape[0] and rec[:, 15].max() >= 1.0:
        status = "contact"
    return rec, t_hat * plant.kappa, status
