"""Rotating-frame modal frequencies, instability band and FM rate sensing (thesis 3.3).

The linearised, undamped reduced-order model about the static equilibrium is

    M q̈ + Ω̂ G q̇ + K(Ω̂) q = 0,    K(Ω̂) = K₀ − k_e − Ω̂² N,

(eqs. 3.48-3.49 re-derived; G skew-symmetric after the gap scaling). With q = s e^{iω̂ t̂} the
modal frequencies solve det(K − ω̂² M + i ω̂ Ω̂ G) = 0. For the single-mode model this is the
quartic of eq. 3.54,

    h₄ ω̂⁴ − h₂(Ω̂) ω̂² + c(Ω̂) = 0,   h₄ = m_q m_p,
    h₂ = m_q k_p(Ω̂) + m_p k_q(Ω̂) + Ω̂² G_qp G_pq',      c = k_q(Ω̂) k_p(Ω̂),

(G_qp G_pq' = g² for a symmetric gap), whose roots are eqs. 3.64-3.65. The rate follows from a
measured split s = ω̂₂ − ω̂₁ through s² = h₂/h₄ − 2 √(c/h₄) (eq. 3.66 re-derived: a quadratic in
Ω̂² after squaring). The instability band is c(Ω̂) < 0 (eqs. 3.60-3.61). General N uses the
quadratic eigenvalue problem.

All public functions take rates in deg/s and return frequencies in Hz. The DC tuning that
matches the two axes is :mod:`beamgyro.statics.tuning` (re-exported here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig

from beamgyro._core.result import Result
from beamgyro.device import DeviceError
from beamgyro.numerics.roots import brentq
from beamgyro.statics.tuning import TuningResult, tune_drive_dc, tune_sense_dc

__all__ = [
    "CharacteristicPolynomial",
    "FrequencyResult",
    "InstabilityBand",
    "ScaleFactor",
    "TuningResult",
    "FrequencySweep",
    "characteristic_polynomial",
    "frequency_sweep",
    "instability_band",
    "modal_frequencies",
    "rate_from_split",
    "scale_factor",
    "split_from_rate",
    "tune_drive_dc",
    "tune_sense_dc",
]


def _linear(rom, rate_hat: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return rom.linear_matrices(rate_hat)


def _qep_frequencies(mass: np.ndarray, gyro: np.ndarray, stiff: np.ndarray) -> np.ndarray:
    """Eigenvalues λ of (λ² M + λ G + K) v = 0 via the companion form (sorted by imag part)."""
    n = mass.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-stiff, -gyro]])
    b = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), mass]])
    lam = eig(a, b, right=False)
    return lam


@dataclass(frozen=True, eq=False, repr=False)
class CharacteristicPolynomial(Result):
    """Single-mode characteristic quartic h₄ ω⁴ − h₂ ω² + c = 0 at one rate (nondimensional).

    h₂ = h20 + h22 Ω̂², c = c0 + c2 Ω̂² + c4 Ω̂⁴ (eqs. 3.54-3.59, 3.80-3.82 re-derived).

    Attributes
    ----------
    h4, h20, h22 : float
        Coefficients of ω⁴ and of the ω² term.
    c0, c2, c4 : float
        Coefficients of the constant term.
    """

    h4: float
    h20: float
    h22: float
    c0: float
    c2: float
    c4: float

    def roots_squared(self, rate_hat: float) -> tuple[complex, complex]:
        """ω̂₁², ω̂₂² (eqs. 3.64-3.65)."""
        h2 = self.h20 + self.h22 * rate_hat**2
        c = self.c0 + self.c2 * rate_hat**2 + self.c4 * rate_hat**4
        disc = complex(h2**2 - 4.0 * self.h4 * c)
        r = disc**0.5
        return ((h2 - r) / (2 * self.h4), (h2 + r) / (2 * self.h4))

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the six nondimensional coefficients (0-d variables)."""
        from beamgyro._core.serialize import dataset, var

        names = {"h4": "coefficient of omega^4", "h20": "h2 at zero rate",
                 "h22": "coefficient of Omega^2 in h2", "c0": "c at zero rate",
                 "c2": "coefficient of Omega^2 in c", "c4": "coefficient of Omega^4 in c"}
        return dataset({k: var((), getattr(self, k), "1", f"{v} (nondimensional)")
                        for k, v in names.items()})


def characteristic_polynomial(rom) -> CharacteristicPolynomial:
    """Coefficients of the single-mode quartic from the ROM's linearisation.

    Parameters
    ----------
    rom : ReducedOrderModel
        A single-mode model (one mode per axis).

    Returns
    -------
    CharacteristicPolynomial
        The coefficients h₄, h₂₀, h₂₂, c₀, c₂, c₄ (nondimensional).
    """
    if rom.n_dof != 2:
        raise ValueError(f"n_modes = {rom.n_dof}: the closed-form quartic needs one mode per axis")
    m0, g1, k0 = _linear(rom, 0.0)
    _, _, k1 = _linear(rom, 1.0)
    n = k0 - k1  # K(Ω̂) = K0 − Ω̂² N
    mq, mp = m0[0, 0], m0[1, 1]
    kq0, kp0 = k0[0, 0], k0[1, 1]
    nq, np_ = n[0, 0], n[1, 1]
    gg = -g1[0, 1] * g1[1, 0]
    return CharacteristicPolynomial(
        h4=mq * mp,
        h20=mq * kp0 + mp * kq0,
        h22=-(mq * np_ + mp * nq) + gg,
        c0=kq0 * kp0,
        c2=-(kq0 * np_ + kp0 * nq),
        c4=nq * np_,
    )


@dataclass(frozen=True, eq=False, repr=False)
class FrequencyResult(Result):
    """Rotating-frame modal frequencies [Hz] at one rate, and the inertial-frame ones (λ ± Ω).

    Attributes
    ----------
    rate_deg_s : float
        Rotation rate [deg/s].
    lower_hz, upper_hz : float
        The two fundamental frequencies in the rotating frame [Hz].
    split_hz : float
        upper − lower [Hz], the FM read-out.
    inertial_hz : list of float
        λ ± Ω of both modes [Hz].
    stable : bool
        False inside the instability band (the lost frequency is reported as 0).
    """

    rate_deg_s: float
    lower_hz: float
    upper_hz: float
    split_hz: float
    inertial_hz: list[float]
    stable: bool

    def to_dict(self) -> dict:
        """The ``beamgyro frequencies --json`` shape."""
        return {
            "rate_deg_s": self.rate_deg_s,
            "lower_hz": self.lower_hz,
            "upper_hz": self.upper_hz,
            "split_hz": self.split_hz,
            "inertial_hz": self.inertial_hz,
            "stable": self.stable,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: the two modal frequencies, split, and λ ± Ω along ``inertial``."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"lower_hz": var((), self.lower_hz, "Hz", "lower rotating-frame modal frequency"),
             "upper_hz": var((), self.upper_hz, "Hz", "upper rotating-frame modal frequency"),
             "split_hz": var((), self.split_hz, "Hz", "modal frequency split"),
             "inertial_hz": var("inertial", self.inertial_hz, "Hz",
                                "inertial-frame pseudo-modal frequencies lambda +- Omega"),
             "rate_deg_s": var((), self.rate_deg_s, "deg/s", "rotation rate")},
            attrs={"stable": self.stable})


def _two_dof_omegas(mass: np.ndarray, gyro: np.ndarray, stiff: np.ndarray
                    ) -> tuple[float, float, bool] | None:
    """Stable closed form of the single-mode quartic (eqs. 3.64-3.65) for Ω̂-scaled G.

    disc = h₂² − 4h₄c is evaluated as (m_q k_p − m_p k_q)² + 2g²(m_q k_p + m_p k_q) + g⁴
    (g² = −G_qp G_pq already multiplied by Ω̂²), a sum of non-negative terms when both
    stiffnesses are positive, so small splits keep their digits. Returns None when K is not
    diagonal (then the QEP is used).
    """
    if abs(stiff[0, 1]) + abs(stiff[1, 0]) > 1e-14 * (abs(stiff[0, 0]) + abs(stiff[1, 1])):
        return None
    mq, mp = mass[0, 0], mass[1, 1]
    kq, kp = stiff[0, 0], stiff[1, 1]
    g2 = -gyro[0, 1] * gyro[1, 0]
    h4 = mq * mp
    h2 = mq * kp + mp * kq + g2
    c = kq * kp
    disc = (mq * kp - mp * kq) ** 2 + 2.0 * g2 * (mq * kp + mp * kq) + g2**2
    if disc < 0:
        return None
    root = math.sqrt(disc)
    w2_hi = (h2 + root) / (2.0 * h4)
    w2_lo = 2.0 * c / (h2 + root)
    if w2_lo <= 0 or w2_hi <= 0:
        return (0.0, math.sqrt(max(w2_hi, 0.0)), False)
    lo, hi = math.sqrt(w2_lo), math.sqrt(w2_hi)
    return (lo, hi, True)


def modal_frequencies(rom, rate_deg_s: float) -> FrequencyResult:
    """Undamped modal frequencies in the rotating frame at ``rate_deg_s`` (eq. 3.54).

    The two lowest (fundamental) frequencies are returned; ``inertial_hz`` are the
    pseudo-modal frequencies λ ± Ω seen from the inertial frame (eqs. 3.62-3.63). Inside the
    instability band a real positive eigenvalue appears: ``stable`` is False and the lost
    frequency is reported as 0. One mode per axis uses the cancellation-free closed form of
    the quartic; more modes the quadratic eigenvalue problem.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (:func:`beamgyro.rom.build.rom_at`).
    rate_deg_s : float
        Rotation rate Ω [deg/s].

    Returns
    -------
    FrequencyResult
        The two fundamental frequencies [Hz], their split, the inertial-frame frequencies and
        the stability.
    """
    groups = rom.groups
    rate_hat = groups.rate_hat_from_deg_s(rate_deg_s)
    m, g, k = _linear(rom, rate_hat)
    closed = _two_dof_omegas(m, rate_hat * g, k) if rom.n_dof == 2 else None
    if closed is not None:
        w_lo, w_hi, stable = closed
        omegas = np.array([w_lo, w_hi])
    else:
        lam = _qep_frequencies(m, rate_hat * g, k)
        stable = bool(np.all(lam.real < 1e-9 * max(1.0, float(np.max(np.abs(lam))))))
        omegas = np.sort(np.abs(lam.imag[lam.imag > 0]))
        if omegas.size < 2:
            omegas = np.concatenate([np.zeros(2 - omegas.size), omegas])
    lo, hi = (groups.hz_from_nondim(float(w)) for w in omegas[:2])
    split = groups.hz_from_nondim(float(omegas[1] - omegas[0]))
    if closed is not None and stable:
        mq, mp = m[0, 0], m[1, 1]
        g2 = -(rate_hat * g[0, 1]) * (rate_hat * g[1, 0])
        disc = (mq * k[1, 1] - mp * k[0, 0]) ** 2 + 2.0 * g2 * (mq * k[1, 1] + mp * k[0, 0]) \
            + g2**2
        # ω₂ − ω₁ = (ω₂² − ω₁²)/(ω₂ + ω₁) = √disc / (h₄ (ω₁ + ω₂)): no cancellation
        split = groups.hz_from_nondim(math.sqrt(disc) / (mq * mp * (omegas[0] + omegas[1])))
    rate_hz = abs(rate_deg_s) / 360.0
    inertial = sorted(f for w in (lo, hi) for f in (abs(w - rate_hz), w + rate_hz))
    return FrequencyResult(float(rate_deg_s), lo, hi, split, inertial, stable)


def split_from_rate(rom, rate_deg_s: float) -> float:
    """Modal frequency split λ₂ − λ₁ [Hz] at ``rate_deg_s`` (forward FM calibration).

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (:func:`beamgyro.rom.build.rom_at`).
    rate_deg_s : float
        Rotation rate Ω [deg/s].

    Returns
    -------
    float
        The split [Hz].
    """
    return modal_frequencies(rom, rate_deg_s).split_hz


def rate_from_split(rom, split_hz: float) -> float:
    """Rotation rate [deg/s] from a measured modal split [Hz] (inverse FM calibration).

    The split grows monotonically with abs(Ω) from the zero-rate mismatch up to the instability
    band, so the rate is the root of split(Ω) = ``split_hz`` on that interval, found by Brent's
    method on the eigenvalue-based forward map (eq. 3.66 re-derived gives the same root in
    closed form, split² = h₂/h₄ − 2 √(c/h₄), but loses digits to cancellation for small
    splits). Raises ``DeviceError`` when the split is below the zero-rate mismatch or beyond the
    largest split reachable below the band.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (:func:`beamgyro.rom.build.rom_at`).
    split_hz : float
        Measured modal split [Hz].

    Returns
    -------
    float
        Rotation rate [deg/s] (non-negative).
    """
    if not math.isfinite(split_hz) or split_hz < 0:
        raise DeviceError(f"split_hz = {split_hz!r}: must be a finite number >= 0")
    split0 = split_from_rate(rom, 0.0)
    if split_hz < split0 * (1 - 1e-12):
        raise DeviceError(
            f"split_hz = {split_hz:g}: below the zero-rate mismatch {split0:.6g} Hz; no rate "
            "produces it"
        )
    if split_hz <= split0:
        return 0.0
    band = instability_band(rom)
    top = band.lower_rate_deg_s if band.lower_rate_deg_s is not None else 1e9
    top *= 1 - 1e-9
    # bracket: grow from a Coriolis-slope estimate
    k = scale_factor(rom).scale_factor_hz_per_deg_s
    hi = min(top, 2.0 * split_hz / k if k > 0 else top)
    while split_from_rate(rom, hi) < split_hz and hi < top:
        hi = min(top, 4.0 * hi)
    if split_from_rate(rom, hi) < split_hz:
        raise DeviceError(
            f"split_hz = {split_hz:g}: larger than any split below the instability band"
        )
    return float(brentq(lambda r: split_from_rate(rom, r) - split_hz, 0.0, hi,
                        xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=200))


@dataclass(frozen=True, eq=False, repr=False)
class ScaleFactor(Result):
    """Mechanical scale factor of the FM gyroscope.

    At small rate the split obeys split² = mismatch² + (k Ω)² + O(Ω⁴) (expansion of the
    re-derived eq. 3.66), so a matched device has split = k Ω while a mismatched one starts
    quadratically, split ≈ mismatch + (k Ω)²/(2 mismatch).

    Attributes
    ----------
    scale_factor_hz_per_deg_s : k [Hz per deg/s], the Coriolis (matched-limit) slope of the
        split; k² = (h₂₂/h₄ − c₂/√(c₀ h₄))/360² in the notation of
        :class:`CharacteristicPolynomial`.
    split_at_1_deg_s_hz : the split at Ω = 1 °/s (the thesis' definition, section 3.3.4). For
        mismatched frequencies it is dominated by the zero-rate mismatch, not by the rate.
    split_change_at_1_deg_s_hz : split(1 °/s) − split(0): what 1 °/s actually changes.
    mismatch_hz : split at zero rate.
    """

    scale_factor_hz_per_deg_s: float
    split_at_1_deg_s_hz: float
    split_change_at_1_deg_s_hz: float
    mismatch_hz: float

    def to_dict(self) -> dict:
        """The ``beamgyro scale-factor --json`` shape."""
        return {
            "scale_factor_hz_per_deg_s": self.scale_factor_hz_per_deg_s,
            "split_at_1_deg_s_hz": self.split_at_1_deg_s_hz,
            "split_change_at_1_deg_s_hz": self.split_change_at_1_deg_s_hz,
            "mismatch_hz": self.mismatch_hz,
        }

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset of the four numbers (0-d variables)."""
        from beamgyro._core.serialize import dataset, var

        return dataset({
            "scale_factor_hz_per_deg_s": var((), self.scale_factor_hz_per_deg_s, "Hz/(deg/s)",
                                             "Coriolis slope of the modal split"),
            "split_at_1_deg_s_hz": var((), self.split_at_1_deg_s_hz, "Hz",
                                       "modal split at 1 deg/s"),
            "split_change_at_1_deg_s_hz": var((), self.split_change_at_1_deg_s_hz, "Hz",
                                              "split(1 deg/s) - split(0)"),
            "mismatch_hz": var((), self.mismatch_hz, "Hz", "modal split at zero rate")})


def scale_factor(rom) -> ScaleFactor:
    """Scale factor (Hz per deg/s) of the modal split; see :class:`ScaleFactor`.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (:func:`beamgyro.rom.build.rom_at`).

    Returns
    -------
    ScaleFactor
        The Coriolis slope k, the split at 1 deg/s and the zero-rate mismatch.
    """
    cp = characteristic_polynomial(rom)
    k2 = cp.h22 / cp.h4 - cp.c2 / math.sqrt(cp.c0 * cp.h4)
    k = math.sqrt(max(k2, 0.0)) / 360.0  # nondim split per Ω̂ -> Hz per deg/s
    s0 = split_from_rate(rom, 0.0)
    s1 = split_from_rate(rom, 1.0)
    return ScaleFactor(k, s1, s1 - s0, s0)


@dataclass(frozen=True, eq=False, repr=False)
class InstabilityBand(Result):
    """Rotation-rate band [deg/s] where c(Ω) < 0 (eqs. 3.60-3.61); None when there is none.

    Attributes
    ----------
    lower_rate_deg_s, upper_rate_deg_s : float or None
        Edges of the band [deg/s].
    """

    lower_rate_deg_s: float | None
    upper_rate_deg_s: float | None

    def to_dict(self) -> dict:
        """The ``beamgyro instability --json`` shape."""
        return {"lower_rate_deg_s": self.lower_rate_deg_s,
                "upper_rate_deg_s": self.upper_rate_deg_s}

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: band edges (NaN without a band; ``attrs["has_band"]`` 0/1)."""
        from beamgyro._core.serialize import dataset, var

        return dataset(
            {"lower_rate_deg_s": var((), self.lower_rate_deg_s, "deg/s",
                                     "onset of the rotation-rate instability"),
             "upper_rate_deg_s": var((), self.upper_rate_deg_s, "deg/s",
                                     "end of the rotation-rate instability")},
            attrs={"has_band": self.lower_rate_deg_s is not None})


def instability_band(rom) -> InstabilityBand:
    """Onset and end of the rotation-rate instability (eqs. 3.60-3.61, re-derived).

    For one mode per axis c(Ω̂) = k_q(Ω̂) k_p(Ω̂) with k(Ω̂) = k − Ω̂² N, so the band is bounded
    by Ω̂² = k_q/N_q and k_p/N_p; it is empty (None) when the two coincide (symmetric device)
    or when an axis never softens (N ≤ 0).

    Parameters
    ----------
    rom : ReducedOrderModel
        A single-mode model (one mode per axis).

    Returns
    -------
    InstabilityBand
        The lower and upper rate [deg/s], or None for both.
    """
    if rom.n_dof != 2:
        raise ValueError(f"n_modes = {rom.n_dof}: the band formula needs one mode per axis")
    _, _, k0 = _linear(rom, 0.0)
    _, _, k1 = _linear(rom, 1.0)
    n = np.diag(k0 - k1)
    k = np.diag(k0)
    if np.any(n <= 0):
        return InstabilityBand(None, None)
    x1, x2 = sorted(k / n)
    if x2 - x1 <= 1e-9 * x2:
        return InstabilityBand(None, None)
    g = rom.groups
    return InstabilityBand(g.rate_deg_s_from_hat(math.sqrt(x1)),
                           g.rate_deg_s_from_hat(math.sqrt(x2)))


@dataclass(frozen=True, eq=False, repr=False)
class FrequencySweep(Result):
    """Rotating-frame modal frequencies [Hz] over a range of rates [deg/s] (Figs. 3.4-3.8).

    Attributes
    ----------
    rate_deg_s : ndarray
        Rotation rates [deg/s].
    lower_hz, upper_hz, split_hz : ndarray
        The two fundamental frequencies and their split [Hz].
    max_real : ndarray
        Largest real part of the eigenvalues (nondimensional; > 0 inside the instability
        band, Fig. 3.5(d)).
    """

    rate_deg_s: np.ndarray
    lower_hz: np.ndarray
    upper_hz: np.ndarray
    split_hz: np.ndarray
    max_real: np.ndarray

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset along ``rate_deg_s``."""
        from beamgyro._core.serialize import dataset, var

        r = "rate_deg_s"
        return dataset(
            {"lower_hz": var(r, self.lower_hz, "Hz", "lower rotating-frame modal frequency"),
             "upper_hz": var(r, self.upper_hz, "Hz", "upper rotating-frame modal frequency"),
             "split_hz": var(r, self.split_hz, "Hz", "modal frequency split"),
             "max_real": var(r, self.max_real, "1",
                             "largest eigenvalue real part (nondimensional; > 0 unstable)")},
            coords={r: var(r, self.rate_deg_s, "deg/s", "rotation rate")})


def frequency_sweep(rom, rates_deg_s: np.ndarray) -> FrequencySweep:
    """Modal frequencies and the largest eigenvalue real part for each rate.

    Parameters
    ----------
    rom : ReducedOrderModel
        The reduced-order model at its operating point (:func:`beamgyro.rom.build.rom_at`).
    rates_deg_s : ndarray
        Rotation rates [deg/s].

    Returns
    -------
    FrequencySweep
        The frequencies [Hz], split and largest eigenvalue real part per rate.
    """
    rates = np.asarray(rates_deg_s, dtype=float)
    lo, hi, re = [], [], []
    for r in rates:
        res = modal_frequencies(rom, float(r))
        m, g, k = _linear(rom, rom.groups.rate_hat_from_deg_s(float(r)))
        lam = _qep_frequencies(m, rom.groups.rate_hat_from_deg_s(float(r)) * g, k)
        lo.append(res.lower_hz)
        hi.append(res.upper_hz)
        re.append(float(np.max(lam.real)))
    lo_a, hi_a = np.array(lo), np.array(hi)
    return FrequencySweep(rates, lo_a, hi_a, hi_a - lo_a, np.array(re))
