"""Nonlinear mechanical-thermal noise on the multiple-scales slow flow (eqs. 6.19-6.26).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import check_number
from beamgyro.noise.labels import to_dataset
from beamgyro.noise.linear import (
    _DEG,
    BOLTZMANN,
    DEFAULT_TEMPERATURE_K,
    LinearGyroscope,
    LinearNoiseResult,
    _excitation,
    _rom_at_rate,
    linear_mtn,
    thermal_energy,
)


# =============================================================================================
# nonlinear analysis (eqs. 6.19-6.26) on the slow flow of beamgyro.perturbation
# =============================================================================================
def _perturbation() -> Any:
    """The multiple-scales module (imported on first use: it compiles its slow flow)."""
    from beamgyro import perturbation

    return perturbation


@dataclass(frozen=True, eq=False, repr=False)
class NonlinearNoiseResult(Result):
    """Nonlinear MTNΩ from the slow flow with the noise force (thesis §6.3-6.4).

    Attributes
    ----------
    vac_v, sigma_hz : AC amplitude [V] and detuning from f_q [Hz].
    mtn_deg_s : nonlinear MTNΩ [°/s] (physical convention).
    mtn_thesis_deg_s : the same with the thesis' convention (× χ m̂_p) [°/s].
    linear_mtn_deg_s : the linear value at the same point (physical).
    ratio : mtn_deg_s / linear_mtn_deg_s.
    noise_sense_amplitude : abs(v_c) of the noise-only steady state (Ω = V_AC = 0) [gap].
    drive_amplitude : first-order drive amplitude abs(w_c) of the signal solution [gap].
    drive_amplitude_linear : the linear drive amplitude [gap].
    stable : stability of the signal steady state (slow-flow Jacobian).
    n_drive_states : number of drive steady states at (σ, V_AC) (> 1: multi-valued).
    success, message : False with NaN values and the reason when the slow flow is unavailable
        (several modes per axis, no drive motion, no steady state); the message notes a
        multi-valued response (the stable state with the largest drive amplitude is then
        used).
    arw_deg_per_sqrt_h : the angle random walk this MTNΩ implies, linear ARW × ``ratio``
        (the sense is linear, so MTNΩ = ρ √(BW/2) holds here too). The slow flow is the
        third-order multiple-scales approximation of the drive: at V_AC near the onset of
        multi-valuedness its drive amplitude is a few % below the full ROM's, and this ARW a
        few % above the full ROM's (:func:`periodic_orbit_noise`, docs/errata_noise.md).
    """

    vac_v: float
    sigma_hz: float
    mtn_deg_s: float
    mtn_thesis_deg_s: float
    linear_mtn_deg_s: float
    ratio: float
    noise_sense_amplitude: float
    drive_amplitude: float
    drive_amplitude_linear: float
    stable: bool
    n_drive_states: int
    success: bool
    message: str
    arw_deg_per_sqrt_h: float = math.nan

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset (units in each variable's ``attrs["units"]``, netCDF-safe)."""
        return to_dataset(self.__dict__, title="nonlinear MTN (slow flow, thesis §6.3-6.4)")


def _nan_nonlinear(vac: float, sigma: float, lin: LinearNoiseResult | None, message: str
                   ) -> NonlinearNoiseResult:
    nan = math.nan
    return NonlinearNoiseResult(vac, sigma, nan, nan, lin.mtn_deg_s if lin else nan, nan, nan,
                                nan, lin.drive_amplitude if lin else nan, False, 0, False,
                                message)


def nonlinear_mtn(rom: Any, *, vac_v: float | None = None, sigma_hz: float = 0.0,
                  temperature_k: float = DEFAULT_TEMPERATURE_K,
                  bandwidth_hz: float | None = None, boltzmann: float = BOLTZMANN,
                  form: str = "taylor", _flows: tuple | None = None) -> NonlinearNoiseResult:
    r"""Nonlinear MTNΩ from the multiple-scales slow flow with a noise force (eqs. 6.19-6.26).

    The slow flow of :mod:`beamgyro.perturbation` has the normal form
    X_i' = (λ_i − iσ + ν_i abs(X_i)²/4) X_i + κ_ij X_j + 2 F_i (X = x − i y, eqs. 4.46-4.50). The
    thermal force T_n cos Ω_e t on the sense row enters at third order exactly like the AC
    force on the drive row (eq. 6.19-6.20): F_p,n = T_n / (4 i ω_q m_p) (the same rule gives
    the drive's F_q = f_q / (4 i ω_q m_q); checked by the tests). Then (§6.4):

    1. noise only (Ω = V_AC = 0): ρ_p abs(λ_p − iσ + ν_p ρ_p/4)² = 4 abs(F_p,n)² gives the noise
       sense amplitude a_n = √ρ_p;
    2. signal only (no noise): the steady state with the AC drive at σ and the unknown rate Ω
       whose sense amplitude equals a_n; κ_pq = Ω κ'_pq (Coriolis), the Coriolis back-action
       κ_qp X_p on the drive is kept (fixed-point iteration).

    T_n = √(4 θ_p C_pp κ BW) (physical; the thesis convention multiplies by χ m̂_p). Requires one
    mode per axis. When the slow flow is unavailable the result has NaN and says why.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (one mode per axis).
    vac_v : float, optional
        AC amplitude [V] (default: the ROM's).
    sigma_hz : float, optional
        Excitation detuning from the effective drive frequency f_q [Hz].
    temperature_k : float, optional
        T [K] (default 298.15 K).
    bandwidth_hz : float, optional
        Noise bandwidth around the carrier [Hz] (default f_S0/Q_S, eq. 4.53).
    boltzmann : float, optional
        Boltzmann constant k_B [J/K] (default 1.38e-23, eq. 1.1).
    form : {"taylor", "multiplied"}, optional
        Slow-flow derivation form (:func:`beamgyro.perturbation.slow_flow`).
    _flows : tuple, optional
        Internal: precomputed slow flows (zero rate, 1 °/s) and the rate Ω̂ of the second, to
        reuse across calls.

    Returns
    -------
    NonlinearNoiseResult
        The nonlinear MTNΩ, its ratio to the linear value and the steady states used.
    """
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    lin = linear_mtn(rom, vac_v=vac, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     bandwidth_hz=bandwidth_hz, boltzmann=boltzmann)
    if rom.n_drive != 1 or rom.n_sense != 1:
        return _nan_nonlinear(vac, sigma_hz, lin, "the slow flow is single-mode (n_modes=1)")
    pert = _perturbation()
    if vac == 0.0 or rom.drive_dc == 0.0:
        return _nan_nonlinear(vac, sigma_hz, lin, "no drive motion (V_AC = 0 or V_DC = 0)")
    sf0, sf1, rate1 = _flows if _flows is not None else _slow_flows(pert, rom, vac, form)
    bw = lin.bandwidth_hz
    r0 = _rom_at_rate(rom, 0.0)
    kappa_t = r0.groups.kappa
    theta = thermal_energy(r0, lin.temperature_k, boltzmann)
    t_n = math.sqrt(4.0 * theta[1] * r0.damping[1, 1] * kappa_t * bw)
    omega_ref = float(sf0.omega_ref)
    f_noise = t_n / (4.0 * omega_ref * r0.mass[1, 1])
    nf0 = sf0.normal_form(vac)
    s = sf0.sigma_nondim(sigma_hz)
    lam, nu = nf0["lambda"], nf0["nu"]
    # 1. noise-only sense amplitude: ρ |D_p(ρ)|² = 4 |F_n|² (smallest positive root)
    P = np.polynomial.Polynomial
    dp0 = lam[1] - 1j * s
    scale = 4.0 * f_noise**2 / max(abs(dp0) ** 2, 1e-300)
    d_poly = P([dp0, nu[1] * scale / 4.0])
    q = d_poly * P(np.conj(d_poly.coef))
    poly = P([0.0, 1.0]) * P(q.coef.real) - 4.0 * f_noise**2 / scale
    roots = [r.real for r in poly.roots() if r.real > 0 and abs(r.imag) < 1e-6 * abs(r)]
    if not roots:
        return _nan_nonlinear(vac, sigma_hz, lin, "no noise-only steady state found")
    rho_p = min(roots) * scale
    a_noise = math.sqrt(rho_p)
    d_p = lam[1] - 1j * s + nu[1] * rho_p / 4.0
    # 2. signal: drive steady state(s) without rate, then Ω with |X_p| = a_noise
    states = sf0.steady_states(sigma_hz, vac)
    if not states:
        return _nan_nonlinear(vac, sigma_hz, lin, "no drive steady state at (σ, V_AC)")
    stable = [st for st in states if st.stable]
    pick = (stable or states)[-1]
    msg = "ok"
    if len(states) > 1:
        msg = (f"multi-valued response at σ = {sigma_hz:g} Hz ({len(states)} steady states): "
               "the stable state with the largest drive amplitude is used")
    # rate channel only: the Coriolis coefficient is the *change* of κ with Ω̂. At zero rate
    # κ holds the quadrature coupling of the imperfections (ζ_k: in phase with the drive
    # displacement), which is not rate signal and must not be counted as such (issue 22).
    kap_pq, kap_qp = coriolis_coefficients(nf0, sf1.normal_form(vac), rate1)
    xq = complex(pick.u[0], -pick.u[1])
    rate = 0.0
    for _ in range(8):
        rate_new = abs(d_p) * a_noise / (abs(kap_pq) * abs(xq))
        xp = -rate_new * kap_pq * xq / d_p
        # drive with back-action: (λ_q − iσ + ν_q ρ_q/4) X_q = −2F_q − Ω κ'_qp X_p
        rhs = -2.0 * nf0["force"][0] - rate_new * kap_qp * xp
        rho_q = abs(xq) ** 2
        for _ in range(30):  # fixed point on ρ_q (the back-action is a tiny perturbation)
            xq_new = rhs / (lam[0] - 1j * s + nu[0] * rho_q / 4.0)
            if abs(abs(xq_new) ** 2 - rho_q) <= 1e-14 * rho_q:
                break
            rho_q = 0.5 * (rho_q + abs(xq_new) ** 2)
        xq = xq_new
        if abs(rate_new - rate) <= 1e-12 * rate_new:
            rate = rate_new
            break
        rate = rate_new
    mtn = rate / kappa_t / _DEG
    chi1, mp = float(r0.chi[0]), float(r0.mass[1, 1])
    return NonlinearNoiseResult(
        vac_v=vac, sigma_hz=sigma_hz, mtn_deg_s=mtn, mtn_thesis_deg_s=mtn * chi1 * mp,
        linear_mtn_deg_s=lin.mtn_deg_s, ratio=mtn / lin.mtn_deg_s,
        noise_sense_amplitude=a_noise * chi1, drive_amplitude=abs(xq) * float(r0.gamma[0]),
        drive_amplitude_linear=lin.drive_amplitude, stable=bool(pick.stable),
        n_drive_states=len(states), success=True, message=msg,
        arw_deg_per_sqrt_h=lin.arw_deg_per_sqrt_h * mtn / lin.mtn_deg_s)


def coriolis_coefficients(nf0: dict, nf1: dict, rate1: float) -> tuple[complex, complex]:
    """Coriolis coefficients κ'_pq, κ'_qp of the slow flow per unit Ω̂: dκ/dΩ̂ (rate channel).

    κ_ij(Ω̂) = κ⁰_ij + Ω̂ κ'_ij: κ⁰ is the rate-independent coupling of the imperfections (the
    quadrature of ζ_k, in phase with the drive displacement), κ' the Coriolis coupling (in
    phase with the drive velocity). Only κ' converts rate into sense signal, so the scale factor
    of every slow-flow noise figure is built on it (issue 22: the total κ(Ω̂₁)/Ω̂₁ counted the
    quadrature as rate and made the ARW fall as 1/ζ_k).

    Parameters
    ----------
    nf0, nf1 : dict
        Normal forms (:meth:`beamgyro.perturbation.SlowFlow.normal_form`) at zero rate and at
        the rate Ω̂₁.
    rate1 : float
        Ω̂₁, the nondimensional rate of ``nf1`` (nonzero).

    Returns
    -------
    kappa_pq : complex
        κ'_pq (drive into sense) per unit Ω̂.
    kappa_qp : complex
        κ'_qp (sense back into drive) per unit Ω̂.
    """
    d = (np.asarray(nf1["kappa"]) - np.asarray(nf0["kappa"])) / rate1
    return complex(d[1]), complex(d[0])


def _slow_flows(pert: Any, rom: Any, vac: float, form: str) -> tuple[Any, Any, float]:
    """Slow flows at zero rate and at 1 °/s (the Coriolis coefficient κ'_pq = κ_pq / Ω̂)."""
    r0 = _rom_at_rate(rom, 0.0)
    r1 = _rom_at_rate(rom, _DEG)
    return (pert.slow_flow(r0, vac, form), pert.slow_flow(r1, vac, form), float(r1.rate_hat))


def single_valued_vac_max(rom: Any, **options: Any) -> tuple[float, str]:
    """Largest V_AC [V] with a single-valued frequency-response (onset of multi-valuedness).

    Delegates to ``beamgyro.perturbation.multivaluedness_onset`` (the cusp of the fold curve of
    the slow flow, thesis §4.6 and Fig. 6.1); returns (V_AC, "ok" or the reason it failed).
    The onset is computed once per model and options (:func:`beamgyro._core.memo.memo`, shared
    with every other caller that memoises it).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (one mode per axis).
    **options
        Passed to ``beamgyro.perturbation.multivaluedness_onset`` (``sigma_hz``,
        ``scan_points``, ``form``, ``max_drive_amplitude``).

    Returns
    -------
    vac_v : float
        The onset V_AC [V].
    message : str
        "ok", or the reason the onset search failed.
    """
    from beamgyro._core.memo import memo

    fn = _perturbation().multivaluedness_onset
    res = memo(fn, _rom_at_rate(rom, rom.device.operation.rotation_rate), **options)
    if hasattr(res, "vac_v"):
        ok = bool(getattr(res, "success", True))
        return float(res.vac_v), "ok" if ok else str(getattr(res, "message", "failed"))
    return float(res), "ok"




# =============================================================================================
# small-noise analysis of the full nonlinear ROM: linearisation about its periodic orbit
# =============================================================================================
@dataclass(frozen=True, eq=False, repr=False)
class OrbitNoiseResult(Result):
    """Noise-equivalent rate and ARW of the full ROM, linearised about its periodic orbit.

    The analytic value of what ``simulate_noise(model="nonlinear")`` simulates (small noise):
    the drive runs on the periodic orbit of the full ROM at zero rate (shooting), the sense
    axis is linear (its electrostatic force depends on v_c only, and v_c stays ~1e-4 gap), so
    the output noise is the linear one and the scale factor is the Coriolis response to the
    *first harmonic* of the orbit's drive velocity (the higher harmonics fall outside the
    demodulation band). Hence ARW = ARW_linear × abs(signal_linear) / abs(signal_orbit).

    Attributes
    ----------
    vac_v, sigma_hz, excitation_hz : AC amplitude [V], detuning from f_q [Hz], Ω_e/2π [Hz].
    temperature_k, bandwidth_hz : T [K] and BW [Hz] (as in :func:`linear_mtn`).
    drive_amplitude : first harmonic abs(w_c) on the orbit [gap].
    drive_amplitude_linear : the linear drive amplitude (eq. 6.13) [gap].
    drive_phase_rad : lag of the first harmonic of w_c behind the AC force [rad].
    scale_factor_gap_per_deg_s : sense amplitude abs(v_c) per °/s (dΩ at Ω = 0).
    scale_factor_linear_gap_per_deg_s : the linear analysis' scale factor [gap per °/s].
    rate_noise_density_deg_s_per_sqrt_hz : ρ, one-sided, demodulated [°/s/√Hz].
    arw_deg_per_sqrt_h : 60 ρ/√2 [°/√h].
    arw_linear_deg_per_sqrt_h : the linear analysis' ARW [°/√h].
    mtn_deg_s, mtn_thesis_deg_s : MTNΩ in BW (eq. 6.15 definition) [°/s], physical / thesis
        convention.
    ratio : arw / arw_linear.
    stable : the orbit is stable (Floquet multipliers).
    outcome : outcome of the shooting (``"no-drive"`` or ``"error"`` when it did not run).
    success, message : False with NaN values and the reason when no orbit is found (V_AC = 0,
        contact, no convergence); the message notes an unstable orbit.
    """

    vac_v: float
    sigma_hz: float
    excitation_hz: float
    temperature_k: float
    bandwidth_hz: float
    drive_amplitude: float
    drive_amplitude_linear: float
    drive_phase_rad: float
    scale_factor_gap_per_deg_s: float
    scale_factor_linear_gap_per_deg_s: float
    rate_noise_density_deg_s_per_sqrt_hz: float
    arw_deg_per_sqrt_h: float
    arw_linear_deg_per_sqrt_h: float
    mtn_deg_s: float
    mtn_thesis_deg_s: float
    ratio: float
    stable: bool
    outcome: str
    success: bool
    message: str

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset (units in each variable's ``attrs["units"]``, netCDF-safe)."""
        return to_dataset(self.__dict__, title="MTN of the full ROM about its periodic orbit")


def _signal_scale(lg: LinearGyroscope) -> float:
    """Sense amplitude per °/s of a unit complex signal per unit Ω̂ (gap per °/s)."""
    return _DEG * lg.time_unit_s


def periodic_orbit_noise(rom: Any, *, vac_v: float | None = None, sigma_hz: float = 0.0,
                         temperature_k: float = DEFAULT_TEMPERATURE_K,
                         bandwidth_hz: float | None = None, boltzmann: float = BOLTZMANN,
                         samples: int = 256) -> OrbitNoiseResult:
    """Small-noise MTNΩ / ARW of the full nonlinear ROM about its periodic orbit at Ω = 0.

    1. Periodic orbit of the full ROM at (σ, V_AC), zero rate (:func:`beamgyro.shooting.
       periodic_orbit`); one period re-integrated with DOP853 on ``rom.rhs`` and sampled at
       ``samples`` uniform phases; first harmonic X_d of the drive coordinates,
       s_d(t) ≈ Re(X_d e^{iΩ_e t}).
    2. Scale factor dv_c/dΩ at Ω = 0: the Coriolis force −iΩ_e G_sd X_d through the (linear)
       sense receptance, read out as χ·p (the same formula as :class:`LinearGyroscope` with
       the linear drive response replaced by the orbit's first harmonic).
    3. Output noise: the linear one (:meth:`LinearGyroscope.output_noise_psd`; the sense is
       linear at thermal amplitudes and nothing couples the drive motion into the sense
       stiffness at Ω = 0).

    Works for any number of modes; NaN fields with a message when no orbit is found (V_AC = 0,
    contact, no convergence).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (evaluated at zero base rate).
    vac_v : float, optional
        AC amplitude [V] (default: the ROM's).
    sigma_hz : float, optional
        Excitation detuning from the effective drive frequency f_q [Hz].
    temperature_k : float, optional
        T [K] (default 298.15 K).
    bandwidth_hz : float, optional
        Noise bandwidth around the carrier [Hz] (default f_S0/Q_S, eq. 4.53).
    boltzmann : float, optional
        Boltzmann constant k_B [J/K] (default 1.38e-23, eq. 1.1).
    samples : int, optional
        Uniform phase samples of the re-integrated period (first-harmonic extraction).

    Returns
    -------
    OrbitNoiseResult
        Scale factor, ρ, ARW and MTNΩ on the orbit beside the linear analysis' values.
    """
    from scipy.integrate import solve_ivp

    from beamgyro.device import DeviceError

    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    r0 = _rom_at_rate(rom, 0.0)
    lin = linear_mtn(r0, vac_v=vac, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     bandwidth_hz=bandwidth_hz, boltzmann=boltzmann)
    lg = LinearGyroscope.from_rom(r0, vac, lin.temperature_k, boltzmann)
    fe, om = _excitation(r0, sigma_hz)
    sig_lin = abs(lg.signal_per_rate(om))
    nan = math.nan

    def failed(outcome: str, message: str) -> OrbitNoiseResult:
        return OrbitNoiseResult(vac, sigma_hz, fe, lin.temperature_k, lin.bandwidth_hz, nan,
                                lin.drive_amplitude, nan, nan, sig_lin * _signal_scale(lg),
                                nan, nan, lin.arw_deg_per_sqrt_h, nan, nan, nan, False,
                                outcome, False, message)

    if vac == 0.0 or r0.drive_dc == 0.0:
        return failed("no-drive", "no drive motion (V_AC = 0 or V_DC = 0)")
    try:
        from beamgyro.shooting import periodic_orbit

        orb = periodic_orbit(r0, sigma_hz, vac)
    except DeviceError as exc:
        return failed("error", f"periodic orbit: {exc}")
    if not orb.success:
        return failed(orb.outcome, f"periodic orbit: {orb.message}")
    n, nd = r0.n_dof, r0.n_drive
    period = 2.0 * math.pi / om
    t = np.arange(samples) * period / samples
    rv = r0 if r0.drive_ac == vac else r0.with_operation(drive_ac=vac)
    sol = solve_ivp(lambda tt, z: rv.rhs(tt, z, om), (0.0, period),
                    np.asarray(orb.state, float), method="DOP853", rtol=1e-11, atol=1e-14,
                    t_eval=t)
    if not sol.success:
        return failed("error", f"re-integration of the orbit failed: {sol.message}")
    xd = 2.0 * (sol.y[:nd] * np.exp(-1j * om * t)).mean(axis=1)
    s = slice(nd, n)
    force = -1j * om * (lg.gyroscopic[s, :nd] @ xd)
    sig = abs(complex(lg.readout @ (lg.sense_transfer(om) @ force)))
    if sig == 0.0:
        return failed(orb.outcome, "no Coriolis signal on the orbit")
    tu = lg.time_unit_s
    s_v = lg.output_noise_psd(om)
    rho = math.sqrt(2.0 * s_v) / sig / tu / _DEG
    bw = lin.bandwidth_hz
    mtn = math.sqrt(s_v * bw) / sig / tu / _DEG
    mtn_th = math.sqrt(lg.output_noise_psd(om, "thesis") * bw) / sig / tu / _DEG
    wc = complex(lg.drive_readout @ xd)
    arw = 60.0 * rho / math.sqrt(2.0)
    msg = "ok" if orb.stable else "the periodic orbit is unstable (Floquet multipliers)"
    return OrbitNoiseResult(
        vac_v=vac, sigma_hz=sigma_hz, excitation_hz=fe, temperature_k=lin.temperature_k,
        bandwidth_hz=bw, drive_amplitude=abs(wc), drive_amplitude_linear=lin.drive_amplitude,
        drive_phase_rad=float(-np.angle(wc)), scale_factor_gap_per_deg_s=sig * _signal_scale(lg),
        scale_factor_linear_gap_per_deg_s=sig_lin * _signal_scale(lg),
        rate_noise_density_deg_s_per_sqrt_hz=rho, arw_deg_per_sqrt_h=arw,
        arw_linear_deg_per_sqrt_h=lin.arw_deg_per_sqrt_h, mtn_deg_s=mtn, mtn_thesis_deg_s=mtn_th,
        ratio=arw / lin.arw_deg_per_sqrt_h, stable=bool(orb.stable), outcome=orb.outcome,
        success=True, message=msg)
