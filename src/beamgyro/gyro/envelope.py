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
ω_q(1 + κA²). The impedance K_e − ω²M + iωC_e is exact (the steady state is the linear
one, at any mismatch); the diagonal of B = 2iωM + C_e is replaced by
Z_ii/(c_ii/(2m_ii) − iΔ_i), Δ_i = ω_i − ω, ω_i = √(k_ii/m_ii), which places each mode's pole
exactly: the same to first order in Δ_i, but exact for a mode far from the carrier, which
first-order averaging alone misplaces by Δ²/(2ω) (0.26 Hz at Δ = 102 Hz). (Until issue 22 the
detuning k_ii − ω²m_ii itself was replaced by 2ωm_ii(ω_i − ω), which places the pole too but
scales a far mode's static gain by 2ω/(ω_i + ω): AM read 83.07 °/s for 100 on a sense 3.2 kHz
below a 9.6 kHz drive.) The thermal force of
one-sided PSD 4θC (fluctuation-dissipation, as in
:mod:`beamgyro.noise`) enters as the complex envelope F_n = F_r + iF_i with independent white
parts of intensity 4θC each (2f cos θ, −2f sin θ averaged). The drive and sense demodulators
read z_d = γ·a_q, z_s = χ·a_p directly; the electronics (:mod:`beamgyro.gyro.electronics`) are
the same as in the carrier-resolved model, sampled every envelope step, the rebalance PI with
its gains re-discretised for that step (:func:`rebalance_gains`: the closed-loop pole of the
drive-cycle-sampled loop at any step).

Electronics noise: the pick-off's white voltage noise e_n [V/√Hz] over its gain g [V/gap]
is an input-referred deflection noise S_n = (e_n/g)² [gap²/Hz]; demodulated, each of I and
Q has one-sided PSD 2 S_n (variance S_n/Δt per sample of Δt) plus a 1/f part 2 S_n f_c/f
(corner f_c), generated as a sum of Ornstein-Uhlenbeck processes two per decade
(σ_k² = 2 S_n f_c ln r, r the pole ratio, gives Σ S_k(f) ≈ 2 S_n f_c/f).
"""

from __future__ import annotations

import cmath
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from beamgyro._core.compiling import first_call
from beamgyro._core.interrupts import check, deferred, next_chunk
from beamgyro.gyro import electronics as kn
from beamgyro.gyro.inputs import record_every

__all__ = ["envelope_step_s", "rebalance_gains", "run_envelope_model"]


def envelope_step_s(plant: Any, options: Any) -> float:
    """Envelope step of a run: the option, else an eighth of its shortest time constant.

    The time constants are those of the drive and sense modes (τ = 2m/c), the inverse of the
    mismatch plus the Coriolis split (at the input's peak rate) and, for the rebalance
    readout, 2τ_s/b (b the rebalance bandwidth fraction, crossover ω_c = b/τ_s), i.e.
    ω_c Δt ≤ 1/4: four steps per closed-loop time constant, the rate input's hold attenuating
    a sine at the crossover by 0.3 %. The loops are sampled at this step (the PLL and AGC
    crossovers are below 1/τ: ω_c Δt ≤ 1/16 for the defaults); the rebalance PI is
    re-discretised for the step (:func:`rebalance_gains`), so that its sampled loop keeps the
    closed-loop pole of the drive-cycle-sampled loop at any step. The output filter is exact
    for a held input.

    Parameters
    ----------
    plant : GyroPlant
        The linearised plant (:func:`beamgyro.gyro.plant.gyro_plant`).
    options : GyroOptions
        The run's options (``envelope_dt_s``, ``rate_input``, ``readout``, ``loops``).

    Returns
    -------
    float
        The envelope step [s].
    """
    if options.envelope_dt_s is not None:
        return float(options.envelope_dt_s)
    taus = [plant.tau_drive, plant.tau_sense]
    nd = plant.n_drive
    split = abs(options.rate_input.peak_deg_s() * plant.deg * plant.gyroscopic[nd, 0]) / (
        2.0 * plant.mass[nd, nd])
    mism = abs(plant.omega_drive - plant.omega_sense) + split
    if mism > 0:
        taus.append(1.0 / mism)
    if options.readout == "rebalance":  # the sampled rebalance loop: ω_c Δt ≤ 1/4
        taus.append(2.0 * plant.tau_sense / options.loops.rebalance_bandwidth)
    return min(taus) / 8.0 * plant.kappa


def rebalance_gains(kp: complex, ki: float, tau: complex, t_c: float, dt: float
                    ) -> tuple[complex, float]:
    """PI gains of the rebalance loop sampled every ``dt`` equivalent to its gains every ``t_c``.

    The electronics update ũ_k = −P₀⁻¹(K_p e_k + Σ_{j≤k} K_i e_j Δt) once per sample and hold
    it; the sense plant seen by the loop is P₀/(1 + sτ) (:mod:`beamgyro.gyro.loops`), over one
    held sample e_{k+1} = a e_k + (1 − a)P₀ũ_k, a = e^{−Δt/τ}. The loop gain is then
    ((K_p + K_iΔt)z − K_p)(1 − a)/((z − 1)(z − a)): with the zero on the plant pole
    (K_p/(K_p + K_iΔt) = a) the closed loop has the single pole p = 1 − K_iΔt. The carrier-resolved
    model samples once per drive cycle t_c (p_c = 1 − (K_p + K_i t_c)(1 − e^{−t_c/τ}) with the
    designed gains, ω_c t_c ≈ 0.016 for the thesis device); sampled every envelope step Δt
    with the same gains the pole would move by (ω_cΔt + Δt/τ)/2 relative to first order
    (+23 % in the closed-loop bandwidth at ω_cΔt = 1/4, Δt = τ/8). The gains returned place
    the zero on e^{−Δt/τ} and the pole on p_c^{Δt/t_c}: the closed loop at the envelope step
    is the drive-cycle-sampled one seen every Δt, stable for any step (0 < p < 1); at
    Δt = t_c the loop gain K_p + K_iΔt is the designed one and the zero moves from
    τ/(τ + t_c) to e^{−t_c/τ}.

    Parameters
    ----------
    kp : complex
        Designed proportional gain K_p = ω_c τ (nondimensional; complex, ω_c/a, when the
        modes are mismatched, :func:`beamgyro.gyro.loops.design_loops`).
    ki : float
        Designed integral gain K_i = ω_c [per unit nondimensional time].
    tau : complex
        Sense envelope time constant τ_s = 2m/c [nondimensional time]; with mismatched
        modes the complex 1/a, a = 1/τ_s − iΔ (:meth:`GyroPlant.sense_pole`).
    t_c : float
        Sample time of the designed loop, one drive cycle [nondimensional time].
    dt : float
        Sample time of the envelope model [nondimensional time].

    Returns
    -------
    kp_dt : complex
        Proportional gain at the step ``dt`` (nondimensional; real for a real ``tau``).
    ki_dt : float
        Integral gain at the step ``dt`` [per unit nondimensional time].
    """
    if complex(kp).imag == 0.0 and complex(tau).imag == 0.0:
        kp, tau = float(complex(kp).real), float(complex(tau).real)
        p_c = 1.0 - (kp + ki * t_c) * -math.expm1(-t_c / tau)
        if not 0.0 < p_c < 1.0:  # no equivalent first-order loop: keep the design
            return kp, ki
        one_p = -math.expm1(dt / t_c * math.log(p_c))  # 1 − p_c^{Δt/t_c}
        a = math.exp(-dt / tau)
        return a * one_p / -math.expm1(-dt / tau), one_p / dt
    # mismatched modes: the plant pole e^{−Δt/τ} is complex (1/τ = 1/τ_s − iΔ); the zero is
    # placed on it the same way, the closed-loop pole on |p_c|^{Δt/t_c} (real: K_i stays real)
    tau = complex(tau)
    p_c = abs(1.0 - (kp + ki * t_c) * (1.0 - cmath.exp(-t_c / tau)))
    if not 0.0 < p_c < 1.0:
        return kp, ki
    one_p = -math.expm1(dt / t_c * math.log(p_c))
    a = cmath.exp(-dt / tau)
    return a * one_p / (1.0 - a), one_p / dt


class _Flicker:
    """1/f noise of two channels as a sum of OU processes (module doc), carried over chunks."""

    def __init__(self, s_n: float, corner_hz: float, dt_s: float, duration_s: float,
                 rng: np.random.Generator) -> None:
        f_lo = 0.1 / max(duration_s, dt_s)
        f_hi = min(0.5 / dt_s, max(10.0 * corner_hz, 10.0 * f_lo))
        ratio = math.sqrt(10.0)
        n = max(1, int(math.ceil(math.log(f_hi / f_lo) / math.log(ratio))))
        self.f = f_lo * ratio ** np.arange(n)
        sigma2 = 2.0 * s_n * corner_hz * math.log(ratio)
        self.decay = np.exp(-2 * math.pi * self.f * dt_s)
        self.kick = math.sqrt(sigma2) * np.sqrt(1 - self.decay**2)
        self.state = math.sqrt(sigma2) * rng.standard_normal((n, 2))
        self.streams = rng.spawn(n)  # one per component: chunk sizes do not reorder draws

    def draw(self, steps: int) -> np.ndarray:
        from scipy.signal import lfilter

        out = np.zeros((steps, 2))
        for k in range(self.f.size):
            xi = self.streams[k].standard_normal((steps, 2)) * self.kick[k]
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

    Parameters
    ----------
    plant : GyroPlant
        The linearised plant (:func:`beamgyro.gyro.plant.gyro_plant`).
    cfg : numpy.ndarray
        Electronics configuration (:data:`beamgyro.gyro.electronics.N_CFG`,
        :func:`beamgyro.gyro.readout.electronics_setup`); not modified (the rebalance gains
        are re-discretised for the envelope step on a copy, :func:`rebalance_gains`).
    st : numpy.ndarray
        Electronics state (:data:`beamgyro.gyro.electronics.N_STATE`), advanced in place.
    rate : RateInput
        The rate input [deg/s of s] (:func:`beamgyro.gyro.inputs.parse_rate`).
    options : GyroOptions
        The run's options (duration, step, record rate, noise, seed).
    progress : callable or None
        Called as ``progress(done_s, total_s)`` [s] after each compiled chunk.

    Returns
    -------
    record : numpy.ndarray
        (rows, :data:`beamgyro.gyro.electronics.N_REC`) block means, column 0 the time [s].
    t_end_s : float
        Simulated time reached [s].
    outcome : str
        ``"ok"``, ``"contact"``, ``"non-finite"`` or ``"interrupted"``.
    """
    from beamgyro.numerics import status as istatus

    n = plant.mass.shape[0]
    nd = plant.n_drive
    dt_s = envelope_step_s(plant, options)
    dt = dt_s / plant.kappa
    if int(cfg[kn.C_MODE]) == kn.REBALANCE:  # the loop sampled every step (rebalance_gains)
        cfg = cfg.copy()
        # the pole at the set-point's backbone frequency, as the design placed the zero there
        pole = plant.sense_pole(plant.backbone_omega(cfg[kn.C_OSC_D + 5]))
        kp, cfg[kn.C_RKI] = rebalance_gains(
            complex(cfg[kn.C_RKP], cfg[kn.C_RKPI]), cfg[kn.C_RKI], 1.0 / pole,
            2.0 * math.pi / cfg[kn.C_OSC_D], dt)
        cfg[kn.C_RKP], cfg[kn.C_RKPI] = complex(kp).real, complex(kp).imag
    total = int(math.ceil(options.duration_s / dt_s))
    every = record_every(1.0 / dt_s, options.record_rate_hz)
    # one independent stream per noise source (and per flicker component), each drawn in
    # order: the realisation of a seed does not depend on the wall-clock-sized chunks
    rng_th, rng_white, rng_flicker = np.random.default_rng(options.seed).spawn(3)
    sig_th = np.zeros(n)
    noisy_th = options.temperature_k is not None
    if noisy_th:
        from beamgyro.noise.linear import thermal_energy

        theta = np.asarray(thermal_energy(plant.rom, options.temperature_k), float)
        sig_th = np.sqrt(4.0 * theta * np.diag(plant.damping) * dt)
    gain = (options.pickoff_gain_v_per_gap if options.pickoff_gain_v_per_gap is not None
            else max(plant.rom.sense_dc, 1e-12))
    s_n = (options.readout_noise_v_per_sqrt_hz / gain) ** 2
    white = math.sqrt(s_n / dt_s)
    flicker = (_Flicker(s_n, options.readout_noise_corner_hz, dt_s, options.duration_s,
                        rng_flicker)
               if s_n > 0 and options.readout_noise_corner_hz > 0 else None)
    a = np.zeros(n, dtype=np.complex128)
    acc = np.zeros(kn.N_REC + 1)
    acc[kn.N_REC - 1] = -np.inf
    chi = np.ascontiguousarray(plant.chi)
    gam = np.ascontiguousarray(plant.gamma)
    edge = np.ascontiguousarray(np.concatenate(plant.rom.edge_factors), dtype=float)
    edge0 = np.ascontiguousarray(plant.rom.edge_deflections(plant.s0), dtype=float)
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
                thermal = rng_th.standard_normal((nc, 2 * n)) if noisy_th else empty2
                if s_n > 0:
                    elec = white * rng_white.standard_normal((nc, 2))
                    if flicker is not None:
                        elec += flicker.draw(nc)
                else:
                    elec = empty_e
                rec = np.zeros((nc // every + 2, kn.N_REC))
                t1 = time.perf_counter()
                with first_call(kn.run_envelope):  # a warm-up may be compiling it
                    code, t_hat, got, nr = kn.run_envelope(
                        a, plant.mass, plant.damping, plant.stiffness, plant.gyroscopic,
                        plant.rate_stiffness2, plant.drive_force, plant.sense_force, gam, chi,
                        nd, plant.backbone, sig_th, st, cfg, t_hat, nc, dt, plant.kappa,
                        rate.code, rate.param_array, rate.table_t, rate.table_rate, every,
                        rec, acc, thermal, elec, plant.w0, edge, edge0)
                rows.append(rec[:nr].copy())
                done += got
                if code != istatus.OK:
                    status = "contact" if istatus.is_contact(code) else "non-finite"
                    break
                chunk = next_chunk(nc, time.perf_counter() - t1, lo=256, hi=1 << 20)
                if progress is not None:
                    progress(min(done * dt_s, options.duration_s), options.duration_s)
            check()
    except KeyboardInterrupt:
        status = "interrupted"
    rec = np.concatenate(rows) if rows else np.zeros((0, kn.N_REC))
    return rec, t_hat * plant.kappa, status
