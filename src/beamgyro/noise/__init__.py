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
   simulated (noise-free) calibration, overlapping Allan deviation
   (:func:`.allan.overlapping_adev`, the estimator of allantools' ``oadev``) and angle random
   walk with a confidence interval. It is compared with the analytic ARW of the model it
   integrates: the linear analysis for ``model="linear"``, the full ROM linearised about its
   periodic orbit (:func:`periodic_orbit_noise`) for ``model="nonlinear"``. The slow flow's
   MTNΩ (2.) approximates the latter (3 % high at the Table 6.1 point, docs/errata_noise.md).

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

from beamgyro.noise.allan import AllanResult, allan_analysis
from beamgyro.noise.linear import (
    BOLTZMANN,
    DEFAULT_TEMPERATURE_K,
    LinearGyroscope,
    LinearNoiseResult,
    linear_mtn,
    mtn_closed_form,
    sense_bandwidth_hz,
    thermal_energy,
)
from beamgyro.noise.nonlinear import (
    NonlinearNoiseResult,
    OrbitNoiseResult,
    nonlinear_mtn,
    periodic_orbit_noise,
    single_valued_vac_max,
)
from beamgyro.noise.propagator import linear_steady_orbit, ou_propagator
from beamgyro.noise.stochastic import NoiseSimulationResult, simulate_noise
from beamgyro.noise.summary import MTNCurve, NoiseSummary, mtn_vs_vac, noise_summary

__all__ = [
    "BOLTZMANN",
    "DEFAULT_TEMPERATURE_K",
    "AllanResult",
    "LinearGyroscope",
    "LinearNoiseResult",
    "MTNCurve",
    "NoiseSimulationResult",
    "NoiseSummary",
    "NonlinearNoiseResult",
    "OrbitNoiseResult",
    "allan_analysis",
    "linear_mtn",
    "linear_steady_orbit",
    "mtn_closed_form",
    "mtn_vs_vac",
    "noise_summary",
    "nonlinear_mtn",
    "ou_propagator",
    "periodic_orbit_noise",
    "sense_bandwidth_hz",
    "simulate_noise",
    "single_valued_vac_max",
    "thermal_energy",
]

