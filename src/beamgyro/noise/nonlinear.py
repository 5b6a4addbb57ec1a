"""Nonlinear mechanical-thermal noise on the multiple-scales slow flow (eqs. 6.19-6.26).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..device import check_number
from .linear import (
    _DEG,
    BOLTZMANN,
    DEFAULT_TEMPERATURE_K,
    LinearNoiseResult,
    _jsonable,
    _rom_at_rate,
    linear_mtn,
    thermal_energy,
)


# =============================================================================================
# nonlinear analysis (eqs. 6.19-6.26) on the slow flow of beamgyro.perturbation
# =============================================================================================
def _perturbation() -> Any:
    """The multiple-scales module (imported on first use: it compiles its slow flow)."""
    from .. import perturbation

    return perturbation


@dataclass(frozen=True)
class NonlinearNoiseResult:
    """Nonlinear MTNΩ from the slow flow with the noise force (thesis §6.3-6.4).

    Attributes
    ----------
    vac_v, sigma_hz : AC amplitude [V] and detuning from f_q [Hz].
    mtn_deg_s : nonlinear MTNΩ [°/s] (physical convention); ``mtn_thesis_deg_s`` thesis'.
    linear_mtn_deg_s : the linear value at the same point (physical).
    ratio : mtn_deg_s / linear_mtn_deg_s.
    noise_sense_amplitude : |v_c| of the noise-only steady state (Ω = V_AC = 0) [gap].
    drive_amplitude : first-order drive amplitude |w_c| of the signal solution [gap].
    drive_amplitude_linear : the linear drive amplitude [gap].
    stable : stability of the signal steady state (slow-flow Jacobian).
    n_drive_states : number of drive steady states at (σ, V_AC) (> 1: multi-valued).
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

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return _jsonable(self.__dict__.copy())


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
    X_i' = (λ_i − iσ + ν_i |X_i|²/4) X_i + κ_ij X_j + 2 F_i (X = x − i y, eqs. 4.46-4.50). The
    thermal force T_n cos Ω_e t on the sense row enters at third order exactly like the AC
    force on the drive row (eq. 6.19-6.20): F_p,n = T_n / (4 i ω_q m_p) (the same rule gives
    the drive's F_q = f_q / (4 i ω_q m_q); checked by the tests). Then (§6.4):

    1. noise only (Ω = V_AC = 0): ρ_p |λ_p − iσ + ν_p ρ_p/4|² = 4 |F_p,n|² gives the noise
       sense amplitude a_n = √ρ_p;
    2. signal only (no noise): the steady state with the AC drive at σ and the unknown rate Ω
       whose sense amplitude equals a_n; κ_pq = Ω κ'_pq (Coriolis), the Coriolis back-action
       κ_qp X_p on the drive is kept (fixed-point iteration).

    T_n = √(4 θ_p C_pp κ BW) (physical; the thesis convention multiplies by χ m̂_p). Requires one
    mode per axis. When the slow flow is unavailable the result has NaN and says why.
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
    nf1 = sf1.normal_form(vac)
    kap_pq = nf1["kappa"][1] / rate1   # per unit Ω̂
    kap_qp = nf1["kappa"][0] / rate1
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
        n_drive_states=len(states), success=True, message=msg)


def _slow_flows(pert: Any, rom: Any, vac: float, form: str) -> tuple[Any, Any, float]:
    """Slow flows at zero rate and at 1 °/s (the Coriolis coefficient κ'_pq = κ_pq / Ω̂)."""
    r0 = _rom_at_rate(rom, 0.0)
    r1 = _rom_at_rate(rom, _DEG)
    return (pert.slow_flow(r0, vac, form), pert.slow_flow(r1, vac, form), float(r1.rate_hat))


def single_valued_vac_max(rom: Any, **options: Any) -> tuple[float, str]:
    """Largest V_AC [V] with a single-valued frequency-response (onset of multi-valuedness).

    Delegates to ``beamgyro.perturbation.multivaluedness_onset`` (the cusp of the fold curve of
    the slow flow, thesis §4.6 and Fig. 6.1); returns (V_AC, "ok" or the reason it failed).
    """
    fn = _perturbation().multivaluedness_onset
    res = fn(_rom_at_rate(rom, rom.device.operation.rotation_rate), **options)
    if hasattr(res, "vac_v"):
        ok = bool(getattr(res, "success", True))
        return float(res.vac_v), "ok" if ok else str(getattr(res, "message", "failed"))
    return float(res), "ok"


