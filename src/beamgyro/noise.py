r"""Mechanical-thermal noise (MTN) of the beam - rigid body gyroscope (thesis chapter 6).

Three analyses, one set of conventions:

1. **Linear analysis** (eqs. 6.1-6.18, re-derived): the ROM linearised about its static
   equilibrium, drive forced by the first harmonic of the AC voltage, a thermal force at the
   body's centre on the sense axis. :func:`linear_mtn` gives the drive amplitude and phase
   (6.10-6.13), the Coriolis force (6.14), the noise-equivalent rate MTNΩ at any excitation
   frequency (6.15-6.16) and, at resonance, the closed form (6.18, :func:`mtn_closed_form`).
2. **Nonlinear analysis** (eqs. 6.19-6.26): the multiple-scales slow flow of
   :mod:`beamgyro.perturbation` with the noise force added at third order on the sense axis:
   the noise-only sense amplitude (Ω = V_AC = 0), then the rate that produces the same sense
   amplitude with the AC drive on (:func:`nonlinear_mtn`); the onset of multi-valuedness bounds
   V_AC (:func:`single_valued_vac_max`).
3. **Stochastic simulation** (beyond the thesis, :func:`simulate_noise`): the ROM with a thermal
   force on each axis, driven at resonance, synchronously demodulated, converted to rate with a
   simulated (noise-free) calibration, Allan deviation (allantools ``oadev``) and angle random
   walk with a confidence interval.

Conventions (see docs/errata_noise.md for the evidence)
-------------------------------------------------------
* Thermal force (fluctuation-dissipation, eq. 1.1): one-sided PSD 4 k_B T c per Hz, i.e.
  two-sided 2 k_B T c, ⟨F(t)F(t')⟩ = 2 k_B T c δ(t − t'). k_B = 1.38e-23 J/K as in eq. 1.1.
  In the ROM's generalized coordinates the consistent statement is ⟨f_i f_j⟩ = 2 θ_i C_ij δ with
  the ROM's modal damping C (c = m̂ ω̂₀/Q, ω̂₀ the zero-DC frequency, thesis §5.2) and the thermal
  energy θ_i = k_B T / E₀ᵢ in the ROM's energy unit of that row (E₀ = EI_w g_w²/L³ for drive
  rows, EI_w g_v²/L³ for sense rows). For one sense mode this *is* a point force at the body
  centre with the physical damping of the mode referred to that point,
  c_phys = C_pp κ EI_w/(L³ χ²) = m_eff ω₀/Q, m_eff = m L m̂_p/χ² (physically consistent
  default, ``convention="physical"``).
* Temperature default T = 298.15 K: the thesis does not print T; with the conventions below it
  reproduces Tables 6.1/6.2 to ≤ 4e-5 (300 K would give +0.31 %).
* Bandwidth BW (eq. 1.1) is the noise bandwidth *around the carrier* (two-sided about Ω_e,
  "RF" convention); default the full half-power width of the sense resonance,
  BW = D_p/2π = f_S0/Q_S (eq. 4.53 with the ROM's damping; 50.9 Hz at Q = 400). It
  corresponds to a demodulated (rate) bandwidth BW/2.
* MTNΩ (eq. 6.15): the rate whose Coriolis-induced sense *amplitude* equals the rms sense
  response to the thermal force in BW. In terms of the one-sided demodulated rate noise
  density ρ [°/s/√Hz]: MTNΩ = ρ √(BW/2), and the angle random walk (σ_Allan(τ) = N/√τ) is
  N = ρ/√2, ARW [°/√h] = 60 N.
* Thesis convention (``convention="thesis"``, what reproduces Tables 6.1/6.2): (i) the force
  uses the *modal* damping coefficient (c = m_p ω_S/Q_S, m_p the coefficient of p̈, not referred
  to the body centre) but is applied at the body centre (generalized force F_n χ, eq. 6.3):
  a factor χ in amplitude; (ii) eq. 6.16 keeps the sense modal mass m̂_p in the numerator (the
  noise force was not divided by m_p while C_p was): a factor m̂_p. Thesis / physical =
  m̂_p χ = 45.375 for the thesis device. F̂_n of eq. 6.9 must read F_n L³/(EI_w g_v)
  (= F_n/(12 E L g_v α²) for Δ = 1; printed "6", which would double every value).

Units: the ROM is nondimensional (t̂ = t/κ, gap fractions); rates at the API boundary in °/s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla

from .device import DeviceError, check_number

__all__ = [
    "BOLTZMANN",
    "DEFAULT_TEMPERATURE_K",
    "AllanResult",
    "LinearGyroscope",
    "LinearNoiseResult",
    "MTNCurve",
    "NoiseSimulationResult",
    "NonlinearNoiseResult",
    "allan_analysis",
    "linear_mtn",
    "mtn_closed_form",
    "mtn_vs_vac",
    "noise_summary",
    "nonlinear_mtn",
    "ou_propagator",
    "sense_bandwidth_hz",
    "simulate_noise",
    "single_valued_vac_max",
    "thermal_energy",
]

BOLTZMANN = 1.38e-23
"""Boltzmann constant [J/K] as printed in eq. 1.1 (CODATA: 1.380649e-23)."""
DEFAULT_TEMPERATURE_K = 298.15
"""Default absolute temperature [K] (reproduces Tables 6.1/6.2; see module doc)."""

Convention = Literal["physical", "thesis"]
SimModel = Literal["linear", "nonlinear"]
_DEG = math.pi / 180.0


# =============================================================================================
# checks and small helpers
# =============================================================================================

def _convention(convention: str) -> Convention:
    if convention not in ("physical", "thesis"):
        raise DeviceError(f"convention = {convention!r}: must be 'physical' or 'thesis'")
    return convention  # type: ignore[return-value]


def _rom_at_rate(rom: Any, rate_rad_s: float) -> Any:
    """The ROM at another base rate (cheap: coefficients are reused)."""
    if rom.device.operation.rotation_rate == rate_rad_s:
        return rom
    return rom.with_operation(check=False, rotation_rate=rate_rad_s)


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def thermal_energy(rom: Any, temperature_k: float = DEFAULT_TEMPERATURE_K,
                   boltzmann: float = BOLTZMANN) -> np.ndarray:
    """Nondimensional thermal energy θ_i = k_B T / E₀ᵢ of every ROM row (see module doc).

    E₀ = EI_w g_w²/L³ for the drive rows; the sense rows are scaled by 1/r² (r = g_v/g_w) in the
    ROM, i.e. E₀ = EI_w g_v²/L³. With it the Langevin force in nondimensional time has
    ⟨f_i(t̂) f_j(t̂')⟩ = 2 θ_i C_ij δ(t̂ − t̂') and equipartition reads ⟨½ K s²⟩ = ½ θ per mode.
    """
    temperature_k = check_number("temperature_k", temperature_k, positive=True)
    e0 = rom.groups.drive_stiffness_scale * rom.device.electrodes.drive_gap ** 2
    scale = np.asarray(rom.coefficients["row_scale"], dtype=float)
    return boltzmann * temperature_k / e0 * scale


def sense_bandwidth_hz(rom: Any) -> float:
    """Full half-power width of the (first) sense resonance D_p/2π = f_S0/Q_S [Hz] (eq. 4.53).

    f_S0 is the zero-DC sense frequency that the ROM's damping c = m̂ ω̂₀/Q uses (thesis §5.2).
    """
    nd = rom.n_drive
    c, m = rom.damping[nd, nd], rom.mass[nd, nd]
    return float(c / m / (2.0 * math.pi * rom.groups.kappa))


# =============================================================================================
# linear analysis (eqs. 6.1-6.18)
# =============================================================================================
@dataclass(frozen=True, eq=False)
class LinearGyroscope:
    r"""Linear modal gyroscope  M s̈ + (C + Ω G) ṡ + K s = f cos ω t + f_n(t)  (eqs. 6.2-6.3).

    Any consistent units: time in ``time_unit_s`` seconds (κ for the ROM, 1 for SI), rate Ω in
    rad per time unit, s = (drive coordinates, sense coordinates). The sense read-out is the
    body-centre deflection v_c = χ·p; the thermal force on row i has one-sided PSD
    4 θ_i C_ii ``time_unit_s`` per Hz (θ = k_B T in the row's energy unit).

    A lumped two-mass-spring gyroscope is ``M = m I, C = c I, K = k I, G = [[0, −2m], [2m, 0]],
    f = (F_e, 0), χ = (1,), θ = k_B T, time_unit_s = 1``.

    Attributes
    ----------
    mass, damping, stiffness, gyroscopic : (n, n) arrays (stiffness = tangent stiffness at the
        static equilibrium; gyroscopic multiplies Ω).
    drive_force : (n,) first-harmonic force amplitude (drive rows).
    n_drive : number of drive coordinates.
    readout : (n_sense,) χ, sense read-out v_c = χ·p.
    drive_readout : (n_drive,) γ, drive read-out w_c = γ·q.
    thermal_energy : (n,) θ.
    time_unit_s : seconds per time unit.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gyroscopic: np.ndarray
    drive_force: np.ndarray
    n_drive: int
    readout: np.ndarray
    drive_readout: np.ndarray
    thermal_energy: np.ndarray
    time_unit_s: float = 1.0

    @classmethod
    def from_rom(cls, rom: Any, vac_v: float | None = None,
                 temperature_k: float = DEFAULT_TEMPERATURE_K,
                 boltzmann: float = BOLTZMANN) -> LinearGyroscope:
        """Linearisation of the ROM about its static equilibrium at zero rate (eqs. 6.2-6.9).

        The first-harmonic drive force is 2 V_DC V_AC ∂f_el/∂(V_w²) at the equilibrium
        (the V_AC² terms are dropped, as in eq. 6.6).
        """
        vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
        r0 = _rom_at_rate(rom, 0.0)
        m, g, k = r0.linear_matrices(0.0)
        s0 = r0.static_equilibrium_cached
        f1 = 2.0 * r0.drive_dc * vac * np.asarray(r0.electrostatic_force(s0, 1.0, 0.0))
        return cls(np.asarray(m, float), np.asarray(r0.damping, float), np.asarray(k, float),
                   np.asarray(g, float), f1.astype(float), r0.n_drive,
                   np.asarray(r0.chi, float), np.asarray(r0.gamma, float),
                   thermal_energy(r0, temperature_k, boltzmann), float(r0.groups.kappa))

    # -- blocks ------------------------------------------------------------------------------
    def _blocks(self) -> tuple[slice, slice]:
        return slice(0, self.n_drive), slice(self.n_drive, self.mass.shape[0])

    def drive_frequency(self) -> float:
        """Lowest undamped drive frequency ω_q [rad per time unit] (√(K_q/m_q) for one mode)."""
        d, _ = self._blocks()
        lam = np.linalg.eigvals(np.linalg.solve(self.mass[d, d], self.stiffness[d, d])).real
        return float(math.sqrt(np.min(lam)))

    def sense_bandwidth_hz(self) -> float:
        """Full half-power width D_p/2π of the first sense mode [Hz]."""
        i = self.n_drive
        return float(self.damping[i, i] / self.mass[i, i] / (2 * math.pi * self.time_unit_s))

    def drive_response(self, omega: float) -> np.ndarray:
        """Complex drive amplitudes X_q, q(t) = Re(X_q e^{iωt}) (eqs. 6.10-6.13).

        The Coriolis back-action on the drive is neglected (as in eq. 6.2).
        """
        d, _ = self._blocks()
        z = self.stiffness[d, d] - omega**2 * self.mass[d, d] + 1j * omega * self.damping[d, d]
        return np.linalg.solve(z, self.drive_force[d].astype(complex))

    def sense_transfer(self, omega: float) -> np.ndarray:
        """Sense receptance H_p(ω) = (K_p − ω² M_p + iω C_p)⁻¹."""
        _, s = self._blocks()
        z = self.stiffness[s, s] - omega**2 * self.mass[s, s] + 1j * omega * self.damping[s, s]
        return np.linalg.inv(z)

    def coriolis_force(self, omega: float) -> np.ndarray:
        """Complex Coriolis force amplitude on the sense rows per unit rate: −iω G_pq X_q (6.14)."""
        d, s = self._blocks()
        return -1j * omega * (self.gyroscopic[s, d] @ self.drive_response(omega))

    def signal_per_rate(self, omega: float) -> complex:
        """Complex sense read-out amplitude χ·p per unit rate (rad per time unit)."""
        return complex(self.readout @ (self.sense_transfer(omega) @ self.coriolis_force(omega)))

    def output_noise_psd(self, omega: float, convention: Convention = "physical") -> float:
        """One-sided PSD [read-out²/Hz] of v_c at ω due to the thermal sense force.

        ``"physical"``: generalized force PSD 4 θ C (fluctuation-dissipation on every sense mode).
        ``"thesis"``: point force at the body centre, F_n² = 4 θ c BW with c the *modal* damping
        of the first sense mode, times the sense modal mass m̂_p of eq. 6.16 (module doc).
        """
        _, s = self._blocks()
        h = self.sense_transfer(omega)
        tu = self.time_unit_s
        theta = self.thermal_energy[s]
        if _convention(convention) == "physical":
            q = np.diag(4.0 * theta * np.diag(self.damping[s, s]) * tu)
            hv = h.T @ self.readout  # χᵀ H (H symmetric for symmetric K, M, C)
            return float(np.real(hv @ q @ np.conj(hv)))
        i = self.n_drive
        amp = self.readout @ h @ self.readout
        return float(abs(amp) ** 2 * 4.0 * theta[0] * self.damping[i, i] * tu
                     * self.mass[i, i] ** 2)

    def noise_equivalent_rate(self, omega: float, bandwidth_hz: float,
                              convention: Convention = "physical") -> float:
        """MTNΩ [rad/s]: rate whose sense amplitude equals the rms noise response in BW (6.15)."""
        sig = abs(self.signal_per_rate(omega))
        if sig == 0.0:
            return math.inf
        return math.sqrt(self.output_noise_psd(omega, convention) * bandwidth_hz) / sig \
            / self.time_unit_s

    def rate_noise_density(self, omega: float, convention: Convention = "physical") -> float:
        """One-sided demodulated rate-noise density ρ [rad/s/√Hz] = √(2 S_v)/|signal per rate|."""
        return self.noise_equivalent_rate(omega, 2.0, convention)


@dataclass(frozen=True)
class LinearNoiseResult:
    """Linear MTN analysis at one operating point (eqs. 6.10-6.18).

    Attributes
    ----------
    vac_v, sigma_hz, excitation_hz : AC amplitude [V], detuning from f_q [Hz], Ω_e/2π [Hz].
    temperature_k, bandwidth_hz : T [K] and BW [Hz] (module doc).
    drive_amplitude : |w_c| dynamic drive amplitude at the body centre [gap fraction] (6.12).
    drive_phase_rad : θ of q_d = a_q cos(Ω_e t − θ) (6.11), lag behind the AC force, in (0, π).
    coriolis_force_n_per_deg_s : Coriolis force amplitude at the body centre per °/s [N] (6.14).
    noise_force_psd_n2_per_hz : 4 k_B T c_phys at the body centre [N²/Hz] (physical).
    noise_force_rms_n : √(4 k_B T c_phys BW) [N] (eq. 1.1, physical).
    mtn_deg_s : MTNΩ [°/s], physically consistent (default).
    mtn_thesis_deg_s : MTNΩ with the thesis' conventions (reproduces Tables 6.1/6.2).
    thesis_factor : mtn_thesis / mtn (= m̂_p χ for one sense mode).
    rate_noise_density_deg_s_per_sqrt_hz : ρ, one-sided, demodulated.
    arw_deg_per_sqrt_h : angle random walk 60 ρ/√2.
    mtn_closed_form_deg_s : eq. 6.18 (corrected, physical) at resonance; NaN for several modes.
    sense_time_constant_s : 2 m_p/c_p, amplitude time constant of the sense mode [s].
    """

    vac_v: float
    sigma_hz: float
    excitation_hz: float
    temperature_k: float
    bandwidth_hz: float
    drive_amplitude: float
    drive_phase_rad: float
    coriolis_force_n_per_deg_s: float
    noise_force_psd_n2_per_hz: float
    noise_force_rms_n: float
    mtn_deg_s: float
    mtn_thesis_deg_s: float
    thesis_factor: float
    rate_noise_density_deg_s_per_sqrt_hz: float
    arw_deg_per_sqrt_h: float
    mtn_closed_form_deg_s: float
    sense_time_constant_s: float
    success: bool = True
    message: str = "ok"

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return _jsonable(self.__dict__.copy())


def _excitation(rom: Any, sigma_hz: float) -> tuple[float, float]:
    f_q = rom.effective_frequencies_hz()[0]
    fe = f_q + sigma_hz
    if not fe > 0:
        raise DeviceError(f"sigma_hz = {sigma_hz!r}: the excitation frequency f_q + σ must be > 0")
    return fe, rom.groups.nondim_from_hz(fe)


def linear_mtn(rom: Any, *, vac_v: float | None = None, sigma_hz: float = 0.0,
               temperature_k: float = DEFAULT_TEMPERATURE_K, bandwidth_hz: float | None = None,
               boltzmann: float = BOLTZMANN) -> LinearNoiseResult:
    """Linear noise-equivalent rate MTNΩ (eqs. 6.15-6.16 with 6.13) at excitation f_q + σ.

    Parameters
    ----------
    rom : ReducedOrderModel (DC voltages and quality factors of the operating point).
    vac_v : AC amplitude [V] (default: the ROM's).
    sigma_hz : excitation detuning from the effective drive frequency f_q [Hz].
    temperature_k : T [K] (default 298.15 K).
    bandwidth_hz : noise bandwidth around the carrier [Hz] (default f_S0/Q_S, eq. 4.53).
    boltzmann : k_B [J/K] (default 1.38e-23, eq. 1.1).

    Returns
    -------
    LinearNoiseResult (physical value and the thesis-convention value).
    """
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    temperature_k = check_number("temperature_k", temperature_k, positive=True)
    bw = sense_bandwidth_hz(rom) if bandwidth_hz is None else check_number(
        "bandwidth_hz", bandwidth_hz, positive=True)
    lg = LinearGyroscope.from_rom(rom, vac, temperature_k, boltzmann)
    fe, om = _excitation(rom, sigma_hz)
    kappa = lg.time_unit_s
    nd = lg.n_drive
    xq = lg.drive_response(om)
    wc = complex(lg.drive_readout @ xq)
    ok, msg = True, "ok"
    if vac == 0.0 or rom.drive_dc == 0.0:
        ok, msg = False, ("no drive motion (V_AC = 0 or V_DC = 0: the first-harmonic force "
                          "2 V_DC V_AC is zero); MTNΩ is infinite")
    mtn = lg.noise_equivalent_rate(om, bw) / _DEG
    mtn_th = lg.noise_equivalent_rate(om, bw, "thesis") / _DEG
    rho = lg.rate_noise_density(om) / _DEG
    # point quantities at the body centre (first sense mode)
    e0v = rom.groups.drive_stiffness_scale * rom.device.electrodes.sense_gap ** 2
    gv = rom.device.electrodes.sense_gap
    chi1 = float(lg.readout[0])
    c_phys = lg.damping[nd, nd] * kappa * e0v / (gv * chi1) ** 2
    psd_f = 4.0 * boltzmann * temperature_k * c_phys
    fc = np.abs(lg.coriolis_force(om))
    fc_point = float(fc[0]) * kappa * _DEG * e0v / (gv * chi1)
    tau_s = 2.0 * lg.mass[nd, nd] / lg.damping[nd, nd] * kappa
    closed = mtn_closed_form(rom, vac_v=vac, temperature_k=temperature_k, bandwidth_hz=bw,
                             boltzmann=boltzmann) if ok else math.inf
    return LinearNoiseResult(
        vac_v=vac, sigma_hz=sigma_hz, excitation_hz=fe, temperature_k=temperature_k,
        bandwidth_hz=bw, drive_amplitude=abs(wc),
        drive_phase_rad=float(-np.angle(wc)) if wc != 0 else math.nan,
        coriolis_force_n_per_deg_s=fc_point, noise_force_psd_n2_per_hz=psd_f,
        noise_force_rms_n=math.sqrt(psd_f * bw), mtn_deg_s=mtn, mtn_thesis_deg_s=mtn_th,
        thesis_factor=mtn_th / mtn if ok else math.nan,
        rate_noise_density_deg_s_per_sqrt_hz=rho, arw_deg_per_sqrt_h=60.0 * rho / math.sqrt(2),
        mtn_closed_form_deg_s=closed, sense_time_constant_s=tau_s, success=ok, message=msg)


def mtn_closed_form(rom: Any, *, vac_v: float | None = None,
                    temperature_k: float = DEFAULT_TEMPERATURE_K,
                    bandwidth_hz: float | None = None, boltzmann: float = BOLTZMANN,
                    convention: Convention = "physical") -> float:
    """Closed-form MTNΩ at resonance [°/s], eq. 6.18 re-derived (one mode per axis).

    Ω̂_n = (m̂_q ω̂_D/Q_D) F̂_n (1 − γ q_s)² / (2 β_w V_w V_AC γ ℬ), Ω_n = Ω̂_n/κ, with
    ℬ = |G_pq| the gyroscopic coefficient (2 M̂ γχ + (Ĵ_ηη + Ĵ_ζζ − Ĵ_ξξ) ψ'φ' + 2Π), the
    ROM's damping ω̂_D (zero DC, §5.2) and F̂_n = √(4 θ_p C_pp κ BW) (physical). The thesis
    convention multiplies by χ (modal damping applied at the body centre) and by m̂_p (6.16, 𝒜
    of 6.18); the printed 6.18 also carries Γ (= 1 for normalised modes). Returns NaN for more
    than one mode per axis.
    """
    if rom.n_drive != 1 or rom.n_sense != 1:
        return math.nan
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    r0 = _rom_at_rate(rom, 0.0)
    bw = sense_bandwidth_hz(r0) if bandwidth_hz is None else bandwidth_hz
    theta = thermal_energy(r0, temperature_k, boltzmann)
    kappa = r0.groups.kappa
    qs = float(r0.static_equilibrium_cached[0])
    gam, chi = float(r0.gamma[0]), float(r0.chi[0])
    beta = float(r0.coefficients["beta_drive"])
    forcing = 2.0 * beta * r0.drive_dc * vac * gam / (1.0 - gam * qs) ** 2
    if forcing == 0.0:
        return math.inf
    fn_hat = math.sqrt(4.0 * theta[1] * r0.damping[1, 1] * kappa * bw)
    rate_hat = r0.damping[0, 0] * fn_hat / (forcing * abs(r0.gyroscopic[1, 0]))
    if _convention(convention) == "thesis":
        rate_hat *= chi * r0.mass[1, 1]
    return rate_hat / kappa / _DEG


# =============================================================================================
# stochastic simulation
# =============================================================================================
def ou_propagator(a: np.ndarray, noise_cov: np.ndarray, h: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step discretisation of dx = A x dt + B dW (Van Loan 1978).

    Parameters
    ----------
    a : (d, d) drift matrix A.
    noise_cov : (d, d) B Bᵀ (diffusion covariance per unit time).
    h : step.

    Returns
    -------
    phi : e^{Ah}.
    factor : L with L Lᵀ = Σ_h = ∫₀ʰ e^{As} B Bᵀ e^{Aᵀs} ds (eigen-decomposition square root,
        valid for a positive semi-definite Σ_h).
    """
    d = a.shape[0]
    big = np.zeros((2 * d, 2 * d))
    big[:d, :d] = -a
    big[:d, d:] = noise_cov
    big[d:, d:] = a.T
    e = sla.expm(big * h)
    phi = e[d:, d:].T
    sigma = phi @ e[:d, d:]
    sigma = 0.5 * (sigma + sigma.T)
    return phi, _psd_sqrt(sigma)


def _psd_sqrt(sigma: np.ndarray) -> np.ndarray:
    """Lower-triangular-if-possible square root of a symmetric PSD matrix."""
    if not np.any(sigma):
        return np.zeros_like(sigma)
    scale = float(np.max(np.abs(np.diag(sigma))))
    try:
        return np.linalg.cholesky(sigma + 1e-300 * np.eye(sigma.shape[0]))
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(sigma / scale)
        w = np.clip(w, 0.0, None)
        # QR of (V √w)ᵀ gives a lower-triangular factor with the same product
        r = np.linalg.qr((v * np.sqrt(w)).T, mode="r")
        return (r.T * math.sqrt(scale)).copy()


@dataclass(frozen=True, eq=False)
class _Stepper:
    """Exact linear step and the data of the nonlinear remainder for one ROM and rate."""

    phi: np.ndarray
    zre: np.ndarray
    zim: np.ndarray
    chol: np.ndarray
    x_steady: np.ndarray       # periodic steady state of the linearisation at phase 0
    stationary_factor: np.ndarray  # square root of the stationary noise covariance
    minv: np.ndarray
    s0: np.ndarray
    ke: np.ndarray
    f0: np.ndarray
    fac: np.ndarray
    signal: complex            # linear sense read-out amplitude per unit Ω̂ (calibration check)


def _stepper(rom: Any, omega: float, h: float, vac: float, theta: np.ndarray,
             noise_rows: np.ndarray | None) -> _Stepper:
    n = rom.n_dof
    m, _, k = rom.linear_matrices(rom.rate_hat)
    s0 = np.asarray(rom.static_equilibrium_cached, float)
    ceff = rom.damping + rom.rate_hat * rom.gyroscopic
    minv = np.linalg.inv(m)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ k
    a[n:, n:] = -minv @ ceff
    fac = 2.0 * rom.drive_dc * vac * np.asarray(rom.electrostatic_force(s0, 1.0, 0.0), float)
    b = np.concatenate([np.zeros(n), minv @ fac])
    qc = np.zeros((2 * n, 2 * n))
    if noise_rows is not None:
        dn = np.diag(2.0 * theta * np.diag(rom.damping) * noise_rows)
        qc[n:, n:] = minv @ dn @ minv.T
    phi, chol = ou_propagator(a, qc, h)
    rot = complex(math.cos(omega * h), math.sin(omega * h))
    z = np.linalg.solve(1j * omega * np.eye(2 * n) - a, (rot * np.eye(2 * n) - phi) @ b)
    xa = np.linalg.solve(k - omega**2 * m + 1j * omega * ceff, fac.astype(complex))
    x_steady = np.concatenate([xa.real, (1j * omega * xa).real])
    if noise_rows is not None:
        p = sla.solve_continuous_lyapunov(a, -qc)
        stat = _psd_sqrt(0.5 * (p + p.T))
    else:
        stat = np.zeros_like(a)
    ke = rom.electrostatic_stiffness(s0, rom.drive_dc, rom.sense_dc)
    f0 = np.asarray(rom.electrostatic_force(s0, rom.drive_dc, rom.sense_dc), float)
    c = np.ascontiguousarray
    return _Stepper(c(phi), c(z.real), c(z.imag), c(chol), x_steady, stat, c(minv), c(s0),
                    c(ke, dtype=float), c(f0), c(fac), complex(rom.chi @ xa[rom.n_drive:]))


@dataclass(frozen=True)
class AllanResult:
    """Overlapping Allan deviation of a rate record and the angle random walk read from it.

    Attributes
    ----------
    tau_s, adev_deg_s, adev_err_deg_s : octave-spaced τ [s], σ(τ) [°/s], its 1-σ error.
    arw_deg_per_sqrt_h : N·60 with N = σ(τ*)√τ* / √(shape(τ*)) (white rate noise,
        σ(τ) = N/√τ); shape is the Allan variance of white noise seen through the sense
        resonator's first-order envelope response with time constant τ_c,
        1 − (τ_c/2τ)(3 − 4e^{−τ/τ_c} + e^{−2τ/τ_c}) (≥ 0.925 at τ* ≥ 20 τ_c).
    ci : (lo, hi) confidence interval of the ARW at ``ci_level`` (χ² with the EDF of the
        overlapping ADEV at τ*, Greenhall's algorithm, white FM noise).
    tau_arw_s : τ* (smallest octave τ ≥ ``white_factor`` τ_c).
    edf : equivalent degrees of freedom at τ*.
    """

    tau_s: np.ndarray
    adev_deg_s: np.ndarray
    adev_err_deg_s: np.ndarray
    arw_deg_per_sqrt_h: float
    ci: tuple[float, float]
    ci_level: float
    tau_arw_s: float
    edf: float
    success: bool
    message: str

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return _jsonable({"tau_s": self.tau_s, "adev_deg_s": self.adev_deg_s,
                          "adev_err_deg_s": self.adev_err_deg_s,
                          "arw_deg_per_sqrt_h": self.arw_deg_per_sqrt_h, "ci": list(self.ci),
                          "ci_level": self.ci_level, "tau_arw_s": self.tau_arw_s,
                          "edf": self.edf, "success": self.success, "message": self.message})


def _envelope_shape(tau: float, tau_c: float) -> float:
    if tau_c <= 0:
        return 1.0
    x = tau / tau_c
    return 1.0 - (3.0 - 4.0 * math.exp(-x) + math.exp(-2.0 * x)) / (2.0 * x)


def allan_analysis(rate_deg_s: np.ndarray, sample_rate_hz: float, tau_c_s: float = 0.0, *,
                   white_factor: float = 20.0, ci_level: float = 0.95,
                   min_averages: int = 8) -> AllanResult:
    """Allan deviation (allantools ``oadev``, octave τ) and the angle random walk.

    Parameters
    ----------
    rate_deg_s : rate samples [°/s] (block averages, spacing 1/sample_rate_hz).
    sample_rate_hz : sampling rate [Hz].
    tau_c_s : envelope time constant of the sense resonator 2 m_p/c_p [s] (0: none).
    white_factor : τ* ≥ white_factor·τ_c (white-noise region).
    ci_level : confidence level of the ARW interval.
    min_averages : the record must span ``min_averages`` τ* (else ``success=False``).
    """
    import allantools
    from scipy.stats import chi2

    y = np.asarray(rate_deg_s, dtype=float)
    n = y.size
    if n < 16:
        return AllanResult(np.empty(0), np.empty(0), np.empty(0), math.nan, (math.nan, math.nan),
                           ci_level, math.nan, math.nan, False,
                           f"only {n} rate samples: too short for an Allan deviation")
    tau0 = 1.0 / sample_rate_hz
    m_star = max(1, math.ceil(white_factor * tau_c_s / tau0))
    m_star = 1 << max(0, math.ceil(math.log2(m_star)))  # on the octave grid
    ok, msg = True, "ok"
    if m_star * min_averages > n:
        m_star = max(1, n // min_averages)
        ok = False
        msg = (f"record of {n * tau0:.3g} s too short: the white-noise region starts at "
               f"{white_factor * tau_c_s:.3g} s and needs {min_averages} averages; ARW read at "
               f"τ = {m_star * tau0:.3g} s (biased low)")
    taus_oct = tau0 * 2.0 ** np.arange(0, int(math.log2(max(1, n // 4))) + 1)
    taus = np.unique(np.concatenate([taus_oct, [m_star * tau0]]))
    t, ad, ade, _ = allantools.oadev(y, rate=sample_rate_hz, data_type="freq", taus=taus)
    i = int(np.argmin(np.abs(t - m_star * tau0)))
    tau_star = float(t[i])
    edf = float(allantools.edf_greenhall(alpha=0, d=2, m=int(round(tau_star / tau0)), N=n,
                                         overlapping=True, modified=False))
    shape = _envelope_shape(tau_star, tau_c_s)
    n_arw = float(ad[i]) * math.sqrt(tau_star / shape)
    lo_q, hi_q = (1 - ci_level) / 2, (1 + ci_level) / 2
    lo = n_arw * math.sqrt(edf / chi2.ppf(hi_q, edf))
    hi = n_arw * math.sqrt(edf / chi2.ppf(lo_q, edf))
    keep = np.isin(np.round(t / tau0), np.round(taus_oct / tau0)) | (np.arange(t.size) == i)
    return AllanResult(t[keep], ad[keep], ade[keep], 60.0 * n_arw, (60.0 * lo, 60.0 * hi),
                       ci_level, tau_star, edf, ok, msg)


@dataclass(frozen=True, eq=False)
class NoiseSimulationResult:
    """Stochastic simulation of the noisy sensor (see :func:`simulate_noise`).

    Attributes
    ----------
    model : "linear" (exact propagator of the linearised ROM) or "nonlinear" (full ROM).
    duration_s, seed, steps_per_period, sample_rate_hz : record length [s], RNG seed, time
        steps per forcing period, rate output rate [Hz] (block averages over whole periods).
    excitation_hz, vac_v, temperature_k : operating point.
    time_s, rate_deg_s : rate output record (zero input rate, thermal noise only).
    sense_power : mean v_c² per block [gap²] (equipartition checks).
    scale_factor_gap_per_deg_s : |sense amplitude| per °/s from the noise-free calibration.
    scale_factor_analytic_gap_per_deg_s : the same from the linear analysis.
    demodulation_phase_rad : phase of the Coriolis response relative to cos Ω_e t.
    drive_amplitude, drive_amplitude_analytic : simulated / linear |w_c| [gap].
    allan : AllanResult (ARW with its confidence interval).
    arw_analytic_deg_per_sqrt_h : linear analytic ARW (physical convention).
    arw_expected_deg_per_sqrt_h : the analytic ARW rescaled to the simulated drive amplitude
        (the noise-equivalent rate is ∝ 1/drive amplitude); equals the analytic one on the
        linear path, the nonlinear prediction on the full ROM.
    rate_noise_density_analytic : ρ [°/s/√Hz].
    sense_time_constant_s : τ_c = 2 m_p/c_p.
    outcome : "ok", "contact" (pull-in during the run), "nonfinite" or "interrupted".
    wall_s, speed : wall-clock seconds and simulated seconds per wall-clock second.
    """

    model: str
    duration_s: float
    seed: int | None
    steps_per_period: int
    sample_rate_hz: float
    excitation_hz: float
    vac_v: float
    temperature_k: float
    time_s: np.ndarray
    rate_deg_s: np.ndarray
    sense_power: np.ndarray
    scale_factor_gap_per_deg_s: float
    scale_factor_analytic_gap_per_deg_s: float
    demodulation_phase_rad: float
    drive_amplitude: float
    drive_amplitude_analytic: float
    allan: AllanResult
    arw_analytic_deg_per_sqrt_h: float
    arw_expected_deg_per_sqrt_h: float
    rate_noise_density_analytic: float
    sense_time_constant_s: float
    outcome: str
    success: bool
    message: str
    wall_s: float
    speed: float

    @property
    def arw_deg_per_sqrt_h(self) -> float:
        """Simulated angle random walk [°/√h]."""
        return self.allan.arw_deg_per_sqrt_h

    def to_dict(self, series: bool = False) -> dict:
        """JSON-ready dictionary (the rate record only with ``series=True``)."""
        out = {k: v for k, v in self.__dict__.items()
               if k not in ("time_s", "rate_deg_s", "sense_power", "allan")}
        out |= {"simulated_arw_deg_per_sqrt_h": self.allan.arw_deg_per_sqrt_h,
                "ci": list(self.allan.ci),
                "allan": {"tau_s": self.allan.tau_s, "adev_deg_s": self.allan.adev_deg_s,
                          "adev_err_deg_s": self.allan.adev_err_deg_s,
                          "tau_arw_s": self.allan.tau_arw_s, "edf": self.allan.edf,
                          "ci_level": self.allan.ci_level, "message": self.allan.message}}
        if series:
            out |= {"time_s": self.time_s, "rate_deg_s": self.rate_deg_s}
        return _jsonable(out)


def _check_kernel_force(st: _Stepper, rom: Any, vac: float) -> None:
    """The compiled remainder must reproduce ``rom.electrostatic_force`` (the one place)."""
    from ._noise_kernels import electrostatic_remainder

    n = rom.n_dof
    y = 1e-3 * np.linspace(0.5, 1.5, n)
    out = np.zeros(n)
    cs = 0.3
    electrostatic_remainder(y, out, st.s0, st.ke, st.f0, st.fac, np.asarray(rom.gamma, float),
                            np.asarray(rom.chi, float), rom.n_drive,
                            float(rom.coefficients["beta_drive"]),
                            float(rom.coefficients["beta_sense"]), rom.drive_dc, vac,
                            rom.sense_dc, cs)
    ref = (np.asarray(rom.electrostatic_force(st.s0 + y, rom.drive_dc + vac * cs, rom.sense_dc))
           - st.f0 - st.ke @ y - st.fac * cs)
    if not np.allclose(out, ref, rtol=1e-9, atol=1e-12 * float(np.max(np.abs(st.f0)) + 1e-30)):
        raise RuntimeError("compiled electrostatic force disagrees with "
                           "ReducedOrderModel.electrostatic_force")


class _Runner:
    """Chunked driver of the compiled kernel (progress, interruption, random numbers)."""

    def __init__(self, rom: Any, st: _Stepper, vac: float, n_per_period: int,
                 steps_per_block: int, nonlinear: bool, half_h: float) -> None:
        self.rom, self.st, self.vac = rom, st, vac
        self.n_per_period, self.spb = n_per_period, steps_per_block
        self.nonlinear, self.half_h = nonlinear, half_h
        k = np.arange(n_per_period)
        self.cos_tab = np.cos(2 * math.pi * k / n_per_period)
        self.sin_tab = np.sin(2 * math.pi * k / n_per_period)
        self.gamma = np.ascontiguousarray(rom.gamma, dtype=float)
        self.chi = np.ascontiguousarray(rom.chi, dtype=float)
        self.k = 0

    def run(self, x: np.ndarray, n_blocks: int, rng: np.random.Generator | None,
            progress: Callable[[int, int], object] | None = None, done0: int = 0,
            total: int = 0) -> tuple[np.ndarray, int, bool]:
        from ._noise_kernels import STATUS_CONTACT, STATUS_NONFINITE, STATUS_OK, run_blocks

        d = x.size
        out = np.zeros((n_blocks, 5))
        chunk = max(1, (1 << 18) // self.spb)
        dummy = np.zeros((1, d))
        r, st = self.rom, self.st
        done, status = 0, STATUS_OK
        interrupted = False
        try:
            while done < n_blocks:
                nb = min(chunk, n_blocks - done)
                noise = dummy if rng is None else rng.standard_normal((nb * self.spb, d))
                status, got = run_blocks(
                    x, self.k, nb, self.spb, self.n_per_period, st.phi, st.zre, st.zim,
                    st.chol, noise, rng is not None, self.cos_tab, self.sin_tab, self.gamma,
                    self.chi, r.n_drive, self.nonlinear, st.minv, st.s0, st.ke, st.f0, st.fac,
                    float(r.coefficients["beta_drive"]), float(r.coefficients["beta_sense"]),
                    float(r.drive_dc), float(self.vac), float(r.sense_dc), self.half_h,
                    out[done:])
                self.k += got * self.spb
                done += got
                if status != STATUS_OK:
                    break
                if progress is not None:
                    progress(done0 + done, total)
        except KeyboardInterrupt:
            interrupted = True
        self.status = {STATUS_OK: "ok", STATUS_CONTACT: "contact",
                       STATUS_NONFINITE: "nonfinite"}[int(status)]
        if interrupted:
            self.status = "interrupted"
        return out[:done], done, self.status == "ok"


def simulate_noise(rom: Any, *, duration_s: float = 10.0, seed: int | None = 0,
                   model: SimModel = "nonlinear", vac_v: float | None = None,
                   sigma_hz: float = 0.0, temperature_k: float = DEFAULT_TEMPERATURE_K,
                   boltzmann: float = BOLTZMANN, steps_per_period: int | None = None,
                   output_rate_hz: float = 1000.0, calibration_rate_deg_s: float = 10.0,
                   noise_axes: Literal["both", "sense"] = "both", white_factor: float = 20.0,
                   ci_level: float = 0.95, initial: Literal["stationary", "rest"] = "stationary",
                   progress: Callable[[int, int], object] | None = None
                   ) -> NoiseSimulationResult:
    """Simulate the noisy gyroscope at zero input rate and read the ARW off an Allan deviation.

    1. Thermal force on every axis with ⟨f_i f_j⟩ = 2 θ_i C_ij δ(t̂ − t̂') (two-sided PSD
       2 k_B T c, module doc), integrated by the exponential Strang splitting of
       :mod:`beamgyro._noise_kernels` (linear part exact in distribution for any step, the
       electrostatic remainder as half kicks). ``model="linear"`` drops the remainder (exact
       propagator of the linearised ROM); ``"nonlinear"`` is the full ROM (thesis eqs. 5.3-5.6).
    2. Drive V_w = V_DC + V_AC cos Ω_e t at f_q + σ; synchronous demodulation of v_c with
       cos/sin Ω_e t, boxcar low-pass over whole forcing periods (rate samples at about
       ``output_rate_hz``).
    3. A noise-free run at ``calibration_rate_deg_s`` gives the scale factor and the phase of
       the Coriolis response; the rate is the projection of (I, Q) on that direction.
    4. Allan deviation and ARW (:func:`allan_analysis`).

    Parameters
    ----------
    rom : ReducedOrderModel.
    duration_s : simulated physical time of the rate record [s].
    seed : seed of the ``numpy.random.Generator`` (reproducible); None for fresh entropy.
    model : "linear" or "nonlinear".
    vac_v, sigma_hz : AC amplitude [V] (default the ROM's) and detuning from f_q [Hz].
    temperature_k, boltzmann : T [K], k_B [J/K].
    steps_per_period : default 16 (linear; exact anyway) or 32 (nonlinear; Strang error ~3e-5 in
        the drive amplitude at V_AC = 0.43 V against shooting).
    noise_axes : thermal force on "both" axes (default) or only the "sense" axis.
    initial : "stationary" (default): start on the periodic steady state of the linearisation
        plus a sample of its stationary thermal distribution (no burn-in needed on the linear
        path); "rest": start at the static equilibrium at rest (the record then contains the
        transient; used by the equipartition test).
    progress : ``progress(blocks_done, blocks_total)`` after every chunk; KeyboardInterrupt
        returns the partial record (``outcome="interrupted"``).

    Returns
    -------
    NoiseSimulationResult. Contact (pull-in) during the run is an outcome, not an exception.
    """
    t_wall = time.perf_counter()
    if model not in ("linear", "nonlinear"):
        raise DeviceError(f"model = {model!r}: must be 'linear' or 'nonlinear'")
    if noise_axes not in ("both", "sense"):
        raise DeviceError(f"noise_axes = {noise_axes!r}: must be 'both' or 'sense'")
    if initial not in ("stationary", "rest"):
        raise DeviceError(f"initial = {initial!r}: must be 'stationary' or 'rest'")
    duration_s = check_number("duration_s", duration_s, positive=True)
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    temperature_k = check_number("temperature_k", temperature_k, positive=True)
    cal_deg = check_number("calibration_rate_deg_s", calibration_rate_deg_s, positive=True)
    output_rate_hz = check_number("output_rate_hz", output_rate_hz, positive=True)
    nonlinear = model == "nonlinear"
    npp = int(steps_per_period or (32 if nonlinear else 16))
    if npp < 4:
        raise DeviceError(f"steps_per_period = {steps_per_period!r}: must be >= 4")
    r0 = _rom_at_rate(rom, 0.0)
    rc = _rom_at_rate(rom, cal_deg * _DEG)
    fe, om = _excitation(r0, sigma_hz)
    kappa = r0.groups.kappa
    h = 2.0 * math.pi / (om * npp)
    periods_per_block = max(1, int(round(fe / output_rate_hz)))
    spb = periods_per_block * npp
    fs = fe / periods_per_block
    n_blocks = max(1, int(math.ceil(duration_s * fs)))
    theta = thermal_energy(r0, temperature_k, boltzmann)
    rows = np.ones(r0.n_dof)
    if noise_axes == "sense":
        rows[: r0.n_drive] = 0.0
    st_noise = _stepper(r0, om, h, vac, theta, rows)
    st_cal = _stepper(rc, om, h, vac, theta, None)
    if nonlinear:
        _check_kernel_force(st_noise, r0, vac)
    lin = linear_mtn(r0, vac_v=vac, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     boltzmann=boltzmann)
    tau_c = lin.sense_time_constant_s
    tau_slow = max(2.0 * r0.mass[i, i] / r0.damping[i, i] for i in range(r0.n_dof)) * kappa
    burn = int(math.ceil(10.0 * tau_slow * fs)) if nonlinear else 0
    rng = np.random.default_rng(seed)
    messages: list[str] = []

    # calibration (noise free): scale factor and phase of the Coriolis response
    cal = _Runner(rc, st_cal, vac, npp, spb, nonlinear, 0.5 * h)
    xc = st_cal.x_steady.copy()
    n_cal = burn + max(4, int(math.ceil(2.0 * tau_c * fs)) if nonlinear else 4)
    out_c, got_c, ok_c = cal.run(xc, n_cal, None)
    if not ok_c or got_c <= burn:
        return _failed_sim(model, duration_s, seed, npp, fs, fe, vac, temperature_k, lin,
                           cal.status, f"calibration run ended: {cal.status}", t_wall)
    iq = out_c[burn:, :2].mean(axis=0) / cal_deg
    wq = out_c[burn:, 3:5].mean(axis=0)
    sf = float(np.hypot(*iq))
    phase = float(math.atan2(iq[1], iq[0]))

    # noise run at zero rate
    run = _Runner(r0, st_noise, vac, npp, spb, nonlinear, 0.5 * h)
    if initial == "rest":
        x = np.zeros(2 * r0.n_dof)
    else:
        x = st_noise.x_steady + st_noise.stationary_factor @ rng.standard_normal(2 * r0.n_dof)
    total = burn + n_blocks
    if burn:
        _, got_b, ok_b = run.run(x, burn, rng, progress, 0, total)
        if not ok_b:
            return _failed_sim(model, duration_s, seed, npp, fs, fe, vac, temperature_k, lin,
                               run.status, f"burn-in ended: {run.status}", t_wall)
    out, got, _ = run.run(x, n_blocks, rng, progress, burn, total)
    outcome = run.status
    if outcome != "ok":
        messages.append(f"noise run ended early ({outcome}) after {got} of {n_blocks} blocks")
    t = (np.arange(got) + 1) / fs
    if sf > 0 and math.isfinite(sf):
        rate = (out[:, 0] * iq[0] + out[:, 1] * iq[1]) / (sf * sf)
        allan = allan_analysis(rate, fs, tau_c, white_factor=white_factor, ci_level=ci_level)
    else:
        rate = np.full(got, np.nan)
        empty = np.empty(0)
        allan = AllanResult(empty, empty, empty, math.nan, (math.nan, math.nan), ci_level,
                            math.nan, math.nan, False, "no Coriolis signal (V_AC = 0 or "
                            "V_DC = 0): no scale factor, no rate record")
    if not allan.success:
        messages.append(allan.message)
    sf_lin = abs(st_cal.signal) / (cal_deg * _DEG * kappa) * _DEG * kappa  # per °/s
    wall = time.perf_counter() - t_wall
    return NoiseSimulationResult(
        model=model, duration_s=got / fs, seed=seed, steps_per_period=npp, sample_rate_hz=fs,
        excitation_hz=fe, vac_v=vac, temperature_k=temperature_k, time_s=t, rate_deg_s=rate,
        sense_power=out[:, 2].copy(), scale_factor_gap_per_deg_s=sf,
        scale_factor_analytic_gap_per_deg_s=sf_lin, demodulation_phase_rad=phase,
        drive_amplitude=float(np.hypot(*wq)), drive_amplitude_analytic=lin.drive_amplitude,
        allan=allan, arw_analytic_deg_per_sqrt_h=lin.arw_deg_per_sqrt_h,
        arw_expected_deg_per_sqrt_h=lin.arw_deg_per_sqrt_h * lin.drive_amplitude
        / float(np.hypot(*wq)) if np.hypot(*wq) > 0 else math.inf,
        rate_noise_density_analytic=lin.rate_noise_density_deg_s_per_sqrt_hz,
        sense_time_constant_s=tau_c, outcome=outcome,
        success=outcome == "ok" and allan.success,
        message="; ".join(messages) or "ok", wall_s=wall, speed=(got / fs) / wall)


def _failed_sim(model: str, duration_s: float, seed: int | None, npp: int, fs: float, fe: float,
                vac: float, temperature_k: float, lin: LinearNoiseResult, outcome: str,
                message: str, t_wall: float) -> NoiseSimulationResult:
    empty = np.empty(0)
    allan = AllanResult(empty, empty, empty, math.nan, (math.nan, math.nan), 0.95, math.nan,
                        math.nan, False, message)
    wall = time.perf_counter() - t_wall
    return NoiseSimulationResult(model, 0.0, seed, npp, fs, fe, vac, temperature_k, empty, empty,
                                 empty, math.nan, math.nan, math.nan, math.nan,
                                 lin.drive_amplitude, allan, lin.arw_deg_per_sqrt_h, math.nan,
                                 lin.rate_noise_density_deg_s_per_sqrt_hz,
                                 lin.sense_time_constant_s, outcome, False, message, wall, 0.0)


# =============================================================================================
# nonlinear analysis (eqs. 6.19-6.26) on the slow flow of beamgyro.perturbation
# =============================================================================================
def _perturbation() -> Any:
    """The multiple-scales module (imported on first use: it compiles its slow flow)."""
    from . import perturbation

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


# =============================================================================================
# curves and summaries (Figs. 6.2-6.3, CLI)
# =============================================================================================
@dataclass(frozen=True, eq=False)
class MTNCurve:
    """MTNΩ vs V_AC (Figs. 6.2-6.3): linear and nonlinear, physical and thesis conventions.

    Attributes
    ----------
    vac_v : AC amplitudes [V].
    linear_deg_s, nonlinear_deg_s : physical MTNΩ [°/s] (NaN where not computed).
    linear_thesis_deg_s, nonlinear_thesis_deg_s : thesis convention [°/s].
    vac_single_valued_max_v : onset of multi-valuedness [V] (NaN if unknown).
    label : operating-point label; ``message`` notes.
    """

    vac_v: np.ndarray
    linear_deg_s: np.ndarray
    nonlinear_deg_s: np.ndarray
    linear_thesis_deg_s: np.ndarray
    nonlinear_thesis_deg_s: np.ndarray
    vac_single_valued_max_v: float
    label: str
    message: str

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return _jsonable(self.__dict__.copy())


def mtn_vs_vac(rom: Any, vac_v: Sequence[float] | np.ndarray | None = None, *,
               points: int = 12, vac_max_v: float | None = None, nonlinear: bool = True,
               sigma_hz: float = 0.0, temperature_k: float = DEFAULT_TEMPERATURE_K,
               bandwidth_hz: float | None = None, label: str = "") -> MTNCurve:
    """MTNΩ vs V_AC up to the onset of multi-valuedness (Figs. 6.2-6.3 kind).

    ``vac_v`` explicit, or ``points`` values in (0, V_max] with V_max = ``vac_max_v`` or the
    onset of multi-valuedness (:func:`single_valued_vac_max`; 1 V when unknown).
    """
    notes: list[str] = []
    vmax = math.nan
    if vac_v is None:
        if vac_max_v is None and nonlinear:
            vmax, note = single_valued_vac_max(rom)
            if not math.isfinite(vmax):
                notes.append(note)
        elif vac_max_v is not None:
            vmax = check_number("vac_max_v", vac_max_v, positive=True)
        top = vmax if math.isfinite(vmax) else (vac_max_v or 1.0)
        vac = np.linspace(top / points, top, points)
    else:
        vac = np.asarray(vac_v, dtype=float)
    lin = [linear_mtn(rom, vac_v=float(v), sigma_hz=sigma_hz, temperature_k=temperature_k,
                      bandwidth_hz=bandwidth_hz) for v in vac]
    nl_phys = np.full(vac.size, np.nan)
    nl_th = np.full(vac.size, np.nan)
    pert = _perturbation() if nonlinear else None
    if pert is not None and rom.n_drive == 1 and rom.n_sense == 1:
        flows = _slow_flows(pert, rom, float(vac[-1]), "taylor")  # V_AC is passed per call
        for i, v in enumerate(vac):
            res = nonlinear_mtn(rom, vac_v=float(v), sigma_hz=sigma_hz,
                                temperature_k=temperature_k, bandwidth_hz=bandwidth_hz,
                                _flows=flows)
            nl_phys[i], nl_th[i] = res.mtn_deg_s, res.mtn_thesis_deg_s
    return MTNCurve(vac, np.array([r.mtn_deg_s for r in lin]), nl_phys,
                    np.array([r.mtn_thesis_deg_s for r in lin]), nl_th, vmax,
                    label or rom.device.name, "; ".join(notes) or "ok")


def noise_summary(rom: Any, *, vac_v: float | None = None, sigma_hz: float = 0.0,
                  temperature_k: float = DEFAULT_TEMPERATURE_K,
                  bandwidth_hz: float | None = None, nonlinear: bool = True) -> dict:
    """The ``beamgyro noise --json`` dictionary (linear, nonlinear, ARW, V_AC bound)."""
    lin = linear_mtn(rom, vac_v=vac_v, sigma_hz=sigma_hz, temperature_k=temperature_k,
                     bandwidth_hz=bandwidth_hz)
    messages = [] if lin.success else [lin.message]
    nl_val = nl_th = vmax = None
    if nonlinear:
        nl = nonlinear_mtn(rom, vac_v=lin.vac_v, sigma_hz=sigma_hz,
                           temperature_k=temperature_k, bandwidth_hz=bandwidth_hz)
        if nl.success:
            nl_val, nl_th = nl.mtn_deg_s, nl.mtn_thesis_deg_s
        if nl.message != "ok":
            messages.append(f"nonlinear: {nl.message}")
        vm, note = single_valued_vac_max(rom)
        vmax = vm if math.isfinite(vm) else None
        if note != "ok":
            messages.append(note)
    else:
        messages.append("nonlinear analysis skipped (--no-nonlinear)")
    return _jsonable({
        "mtn_linear_deg_s": lin.mtn_deg_s,
        "mtn_nonlinear_deg_s": nl_val,
        "rate_noise_density_deg_s_per_sqrt_hz": lin.rate_noise_density_deg_s_per_sqrt_hz,
        "arw_deg_per_sqrt_h": lin.arw_deg_per_sqrt_h,
        "vac_single_valued_max_v": vmax,
        "convention": "physical (fluctuation-dissipation at the body centre)",
        "mtn_linear_thesis_convention_deg_s": lin.mtn_thesis_deg_s,
        "mtn_nonlinear_thesis_convention_deg_s": nl_th,
        "thesis_factor": lin.thesis_factor,
        "mtn_closed_form_deg_s": lin.mtn_closed_form_deg_s,
        "vac_v": lin.vac_v,
        "sigma_hz": lin.sigma_hz,
        "excitation_hz": lin.excitation_hz,
        "temperature_k": lin.temperature_k,
        "bandwidth_hz": lin.bandwidth_hz,
        "drive_amplitude": lin.drive_amplitude,
        "drive_phase_rad": lin.drive_phase_rad,
        "noise_force_rms_n": lin.noise_force_rms_n,
        "coriolis_force_n_per_deg_s": lin.coriolis_force_n_per_deg_s,
        "sense_time_constant_s": lin.sense_time_constant_s,
        "message": "; ".join(messages) or "ok",
    })
