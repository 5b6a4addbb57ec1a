"""Linear mechanical-thermal noise analysis (thesis eqs. 6.1-6.18).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from beamgyro._core.result import Result
from beamgyro.device import DeviceError, check_number
from beamgyro.noise.labels import to_dataset
from beamgyro.rom.linear import LinearPlant, ac_force, harmonic_response

BOLTZMANN = 1.38e-23
"""Boltzmann constant [J/K] as printed in eq. 1.1 (CODATA: 1.380649e-23)."""
DEFAULT_TEMPERATURE_K = 298.15
#: validity ranges (inclusive) of the temperature [K] and the noise bandwidth [Hz]: outside
#: them the figures under- or overflow (a subnormal bandwidth divides by zero)
TEMPERATURE_RANGE_K = (1e-3, 1e5)
BANDWIDTH_RANGE_HZ = (1e-6, 1e9)
"""Default absolute temperature [K] (reproduces Tables 6.1/6.2; see module doc)."""

Convention = Literal["physical", "thesis"]
SimModel = Literal["linear", "nonlinear"]
_DEG = math.pi / 180.0


# =============================================================================================
# checks and small helpers
# =============================================================================================

def _convention(convention: str) -> Convention:
    if convention not in ("physical", "thesis"):
        raise ValueError(f"convention = {convention!r}: must be 'physical' or 'thesis'")
    return convention  # type: ignore[return-value]


def _rom_at_rate(rom: Any, rate_rad_s: float) -> Any:
    """The ROM at another base rate [rad/s, the device's unit] (cheap: coefficients and
    groups are reused; the rate is checked against the rotation limit)."""
    if rom.device.operation.rotation_rate == rate_rad_s:
        return rom
    return rom.with_operation(rotation_rate=rate_rad_s)


def _jsonable(x: Any) -> Any:
    from beamgyro._core.serialize import jsonable

    return jsonable(x)


def thermal_energy(rom: Any, temperature_k: float = DEFAULT_TEMPERATURE_K,
                   boltzmann: float = BOLTZMANN) -> np.ndarray:
    """Nondimensional thermal energy θ_i = k_B T / E₀ᵢ of every ROM row (see module doc).

    E₀ = EI_w g_w²/L³ for the drive rows; the sense rows are scaled by 1/r² (r = g_v/g_w) in the
    ROM, i.e. E₀ = EI_w g_v²/L³. With it the Langevin force in nondimensional time has
    ⟨f_i(t̂) f_j(t̂')⟩ = 2 θ_i C_ij δ(t̂ − t̂') and equipartition reads ⟨½ K s²⟩ = ½ θ per mode.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (its device's drive gap and stiffness scale).
    temperature_k : float, optional
        Absolute temperature T [K] (default 298.15 K; checked against
        :data:`TEMPERATURE_RANGE_K`).
    boltzmann : float, optional
        Boltzmann constant k_B [J/K] (default 1.38e-23, eq. 1.1).

    Returns
    -------
    ndarray, shape (n,)
        θ_i, one per ROM row (dimensionless).
    """
    temperature_k = check_number("temperature_k", temperature_k, low=TEMPERATURE_RANGE_K[0],
                                 high=TEMPERATURE_RANGE_K[1])
    e0 = rom.groups.drive_stiffness_scale * rom.device.electrodes.drive_gap ** 2
    scale = np.asarray(rom.coefficients["row_scale"], dtype=float)
    return boltzmann * temperature_k / e0 * scale


def sense_bandwidth_hz(rom: Any) -> float:
    """Full half-power width of the (first) sense resonance D_p/2π = f_S0/Q_S [Hz] (eq. 4.53).

    f_S0 is the zero-DC sense frequency that the ROM's damping c = m̂ ω̂₀/Q uses (thesis §5.2).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model.

    Returns
    -------
    float
        D_p/2π = c_pp/(2π m_pp κ) [Hz] of the first sense row.
    """
    nd = rom.n_drive
    c, m = rom.damping[nd, nd], rom.mass[nd, nd]
    return float(c / m / (2.0 * math.pi * rom.groups.kappa))


# =============================================================================================
# linear analysis (eqs. 6.1-6.18)
# =============================================================================================
@dataclass(frozen=True, eq=False)
class LinearGyroscope(LinearPlant):
    r"""Linear modal gyroscope  M s̈ + (C + Ω G) ṡ + K s = f cos ω t + f_n(t)  (eqs. 6.2-6.3).

    The linear plant :class:`beamgyro.rom.linear.LinearPlant` (its responses: drive
    response, sense receptance, Coriolis force, signal per rate) with the thermal force.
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
    rate_stiffness2 : (n, n) Ω² coefficient of the stiffness (keyword; None: zero).
    """

    thermal_energy: np.ndarray
    time_unit_s: float = 1.0

    @classmethod
    def from_rom(cls, rom: Any, vac_v: float | None = None,
                 temperature_k: float = DEFAULT_TEMPERATURE_K,
                 boltzmann: float = BOLTZMANN) -> LinearGyroscope:
        """Linearisation of the ROM about its static equilibrium at zero rate (eqs. 6.2-6.9).

        The first-harmonic drive force is 2 V_DC V_AC ∂f_el/∂(V_w²) at the equilibrium
        (the V_AC² terms are dropped, as in eq. 6.6: :func:`beamgyro.rom.linear.ac_force`).
        """
        vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
        r0 = _rom_at_rate(rom, 0.0)
        m, g, k = r0.linear_matrices(0.0)
        f1 = vac * ac_force(r0)
        return cls(np.asarray(m, float), np.asarray(r0.damping, float), np.asarray(k, float),
                   np.asarray(g, float), f1.astype(float), r0.n_drive,
                   np.asarray(r0.chi, float), np.asarray(r0.gamma, float),
                   thermal_energy(r0, temperature_k, boltzmann), float(r0.groups.kappa))

    # -- frequencies -------------------------------------------------------------------------
    def drive_frequency(self) -> float:
        """Lowest undamped drive frequency ω_q [rad per time unit] (√(K_q/m_q) for one mode)."""
        d, _ = self._blocks()
        lam = np.linalg.eigvals(np.linalg.solve(self.mass[d, d], self.stiffness[d, d])).real
        return float(math.sqrt(np.min(lam)))

    def sense_bandwidth_hz(self) -> float:
        """Full half-power width D_p/2π of the first sense mode [Hz]."""
        i = self.n_drive
        return float(self.damping[i, i] / self.mass[i, i] / (2 * math.pi * self.time_unit_s))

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

    def rate_noise_psd(self, omega: float, offset: np.ndarray) -> np.ndarray:
        """One-sided PSD of the demodulated rate channel at baseband offsets (physical).

        The sense read-out noise v_c, demodulated at the carrier ω (any phase: the noise is
        stationary) and divided by the rate-channel scale factor abs(signal per rate), has at
        baseband angular offset δ the PSD (S_v(ω + δ) + S_v(abs(ω − δ)))/abs(signal)²; at
        δ = 0 it is ρ², the square of :meth:`rate_noise_density`. Away from δ = 0 it holds the
        sense resonance, at δ = abs(ω_s − ω) for a mismatched sensor.

        Parameters
        ----------
        omega : float
            Carrier (drive) frequency [rad per time unit].
        offset : ndarray
            Baseband angular offsets δ ≥ 0 [rad per time unit].

        Returns
        -------
        ndarray
            PSD [(rad/s)²/Hz], same shape as ``offset``.
        """
        d = np.asarray(offset, dtype=float)
        sig = abs(self.signal_per_rate(omega))
        if sig == 0.0:
            return np.full(d.shape, math.inf)
        s_v = self._sense_noise_psd(omega + d.ravel()) + self._sense_noise_psd(
            np.abs(omega - d.ravel()))
        return (s_v / sig**2 / self.time_unit_s**2).reshape(d.shape)

    def _sense_noise_psd(self, omegas: np.ndarray) -> np.ndarray:
        """:meth:`output_noise_psd` (physical) at many frequencies at once."""
        _, s = self._blocks()
        hv = harmonic_response(self.mass[s, s], self.damping[s, s], self.stiffness[s, s],
                               np.asarray(omegas, dtype=float).ravel(), self.readout,
                               side="left")
        q = 4.0 * self.thermal_energy[s] * np.diag(self.damping[s, s]) * self.time_unit_s
        return np.real(np.einsum("ki,i,ki->k", hv, q, np.conj(hv)))

    def noise_equivalent_rate(self, omega: float, bandwidth_hz: float,
                              convention: Convention = "physical") -> float:
        """MTNΩ [rad/s]: rate whose sense amplitude equals the rms noise response in BW (6.15)."""
        sig = abs(self.signal_per_rate(omega))
        if sig == 0.0:
            return math.inf
        return math.sqrt(self.output_noise_psd(omega, convention) * bandwidth_hz) / sig \
            / self.time_unit_s

    def rate_noise_density(self, omega: float, convention: Convention = "physical") -> float:
        """One-sided demodulated rate-noise density ρ = √(2 S_v)/abs(signal per rate).

        In rad/s/√Hz.
        """
        return self.noise_equivalent_rate(omega, 2.0, convention)


@dataclass(frozen=True, eq=False, repr=False)
class LinearNoiseResult(Result):
    """Linear MTN analysis at one operating point (eqs. 6.10-6.18).

    Attributes
    ----------
    vac_v, sigma_hz, excitation_hz : AC amplitude [V], detuning from f_q [Hz], Ω_e/2π [Hz].
    temperature_k, bandwidth_hz : T [K] and BW [Hz] (module doc).
    drive_amplitude : abs(w_c) dynamic drive amplitude at the body centre [gap fraction] (6.12).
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
    success, message : False when there is no drive motion (V_AC = 0 or V_DC = 0: MTNΩ is
        infinite); True and "ok" otherwise.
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

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset (units in each variable's ``attrs["units"]``, netCDF-safe)."""
        return to_dataset(self.__dict__, title="linear MTN (thesis eqs. 6.10-6.18)")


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
    rom : ReducedOrderModel
        ReducedOrderModel (DC voltages and quality factors of the operating point).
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

    Returns
    -------
    LinearNoiseResult
        The physical value and the thesis-convention value, with the intermediate quantities.

    Examples
    --------
    The thesis device at its operating point (V_AC = 0.3 V, excitation at f_q):

    >>> from beamgyro.device import Device
    >>> from beamgyro.rom.build import rom_at
    >>> res = linear_mtn(rom_at(Device.thesis()))
    >>> res.success, round(res.mtn_deg_s, 3), round(res.arw_deg_per_sqrt_h, 2)
    (True, 0.453, 3.81)
    """
    sigma_hz = check_number("sigma_hz", sigma_hz)
    vac = rom.drive_ac if vac_v is None else check_number("vac_v", vac_v, nonnegative=True)
    temperature_k = check_number("temperature_k", temperature_k, low=TEMPERATURE_RANGE_K[0],
                                 high=TEMPERATURE_RANGE_K[1])
    bw = sense_bandwidth_hz(rom) if bandwidth_hz is None else check_number(
        "bandwidth_hz", bandwidth_hz, low=BANDWIDTH_RANGE_HZ[0], high=BANDWIDTH_RANGE_HZ[1])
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
    ℬ = abs(G_pq) the gyroscopic coefficient (2 M̂ γχ + (Ĵ_ηη + Ĵ_ζζ − Ĵ_ξξ) ψ'φ' + 2Π), the
    ROM's damping ω̂_D (zero DC, §5.2) and F̂_n = √(4 θ_p C_pp κ BW) (physical). The thesis
    convention multiplies by χ (modal damping applied at the body centre) and by m̂_p (6.16, 𝒜
    of 6.18); the printed 6.18 also carries Γ (= 1 for normalised modes). Returns NaN for more
    than one mode per axis.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model (evaluated at zero base rate).
    vac_v : float, optional
        AC amplitude [V] (default: the ROM's).
    temperature_k : float, optional
        T [K] (default 298.15 K).
    bandwidth_hz : float, optional
        Noise bandwidth [Hz] (default f_S0/Q_S, :func:`sense_bandwidth_hz`).
    boltzmann : float, optional
        Boltzmann constant k_B [J/K] (default 1.38e-23, eq. 1.1).
    convention : {"physical", "thesis"}, optional
        Physically consistent value, or the thesis' conventions (× χ m̂_p).

    Returns
    -------
    float
        MTNΩ [°/s]; NaN for more than one mode per axis, inf without first-harmonic forcing.

    Examples
    --------
    At resonance the closed form agrees with the matrix analysis of :func:`linear_mtn`:

    >>> from beamgyro.device import Device
    >>> from beamgyro.rom.build import rom_at
    >>> rom = rom_at(Device.thesis())
    >>> bool(abs(mtn_closed_form(rom) / linear_mtn(rom).mtn_deg_s - 1.0) < 1e-9)
    True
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


