"""Allan deviation of a rate record and the angle random walk read from it (IEEE Std 952).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from beamgyro.noise.labels import to_dataset
from beamgyro.noise.linear import _jsonable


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
    ci_level : confidence level of ``ci`` (e.g. 0.95).
    tau_arw_s : τ* (smallest octave τ ≥ ``white_factor`` τ_c).
    edf : equivalent degrees of freedom at τ*.
    success, message : False with the reason when the record is too short (fewer than 16
        samples, or shorter than ``min_averages`` τ*: the ARW is then read at a shorter τ and
        biased low) or, in :func:`beamgyro.noise.simulate_noise`, when there is no rate
        record; True and "ok" otherwise.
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

    def to_xarray(self):  # -> xarray.Dataset
        """Labelled dataset: σ(τ) along ``tau`` [s], the ARW and its interval (ci_low/high)."""
        fields = self.__dict__ | {"ci_low_deg_per_sqrt_h": float(self.ci[0]),
                                  "ci_high_deg_per_sqrt_h": float(self.ci[1])}
        return to_dataset(fields, dims={"adev_deg_s": "tau", "adev_err_deg_s": "tau"},
                          coords={"tau": "tau_s"}, skip=("ci",),
                          title="overlapping Allan deviation and angle random walk")


def envelope_shape(tau: float, tau_c: float) -> float:
    """Allan variance of low-passed white rate noise relative to the unfiltered one.

    The factor 1 − (3 − 4e^{−x} + e^{−2x}) / (2x), x = τ/τ_c, of a first-order low-pass of
    time constant τ_c (→ 1 for τ ≫ τ_c).

    Parameters
    ----------
    tau : float
        Averaging time τ [s].
    tau_c : float
        Time constant τ_c of the low-pass [s] (≤ 0: no filter).

    Returns
    -------
    float
        The factor, in [0, 1].
    """
    if tau_c <= 0:
        return 1.0
    x = tau / tau_c
    return 1.0 - (3.0 - 4.0 * math.exp(-x) + math.exp(-2.0 * x)) / (2.0 * x)


def readout_factor(psd: Callable[[np.ndarray], np.ndarray], tau_s: float, tau_c_s: float = 0.0,
                   *, peak_hz: float = 0.0, width_hz: float = 0.0) -> float:
    """Ratio of the ARW :func:`allan_analysis` reads at τ to the white level of a noise PSD.

    The expected overlapping Allan variance of a rate process with one-sided PSD S(f) is
    σ²(τ) = ∫₀^∞ S(f) 2 sin⁴(π f τ)/(π f τ)² df (block averages of whole periods change
    nothing: an Allan variance at τ = m T_b of block averages is the continuous one). The
    ARW read at τ is σ(τ) √(τ/shape(τ, τ_c)) (:func:`allan_analysis`), the white level
    √(S(0)/2). Their ratio is 1 for white noise and for the sense envelope of a matched sensor
    (the shape correction is exact there); a mismatched sensor's sense resonance, demodulated
    to the offset abs(f_s − f_d), adds ∝ 1/τ² and makes it > 1 at small τ.

    Parameters
    ----------
    psd : callable
        S(f) [any unit²/Hz] of an array of frequencies f ≥ 0 [Hz].
    tau_s : float
        Averaging time τ [s] (> 0).
    tau_c_s : float, optional
        Envelope time constant of the sense resonator [s] (as in :func:`allan_analysis`).
    peak_hz, width_hz : float, optional
        Where the PSD has a resonance peak and its full half-power width [Hz] (resolved by
        the quadrature grid; 0: none).

    Returns
    -------
    float
        The ratio (dimensionless).
    """
    f_exact = 40.0 / tau_s    # beyond it sin⁴ is replaced by its mean 3/8 (error ≲ 1e-3)
    grids = [np.linspace(0.0, f_exact, 20001)[1:],
             np.geomspace(f_exact, 20.0 * max(peak_hz + width_hz, f_exact), 4001)[1:]]
    if width_hz > 0.0:
        grids.append(np.linspace(max(peak_hz - 60.0 * width_hz, 1e-9 * f_exact),
                                 peak_hz + 60.0 * width_hz, 8001))
    f = np.unique(np.concatenate(grids))
    x = math.pi * f * tau_s
    h = np.where(f < f_exact, 2.0 * np.sin(x) ** 4, 0.75) / x**2
    var = float(np.trapezoid(np.asarray(psd(f), dtype=float) * h, f))
    white = float(np.asarray(psd(np.zeros(1)), dtype=float)[0])
    return math.sqrt(var * tau_s / envelope_shape(tau_s, tau_c_s) / (white / 2.0))


def allan_analysis(rate_deg_s: np.ndarray, sample_rate_hz: float, tau_c_s: float = 0.0, *,
                   white_factor: float = 20.0, ci_level: float = 0.95,
                   min_averages: int = 8) -> AllanResult:
    """Allan deviation (allantools ``oadev``, octave τ) and the angle random walk.

    Parameters
    ----------
    rate_deg_s : ndarray
        Rate samples [°/s] (block averages, spacing 1/sample_rate_hz).
    sample_rate_hz : float
        Sampling rate [Hz].
    tau_c_s : float, optional
        Envelope time constant of the sense resonator 2 m_p/c_p [s] (0: none).
    white_factor : float, optional
        The ARW is read at τ* ≥ white_factor·τ_c (white-noise region).
    ci_level : float, optional
        Confidence level of the ARW interval.
    min_averages : int, optional
        The record must span ``min_averages`` τ* (else ``success=False``).

    Returns
    -------
    AllanResult
        σ(τ) on the octave τ grid, the ARW [°/√h] read at τ* and its confidence interval.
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
    shape = envelope_shape(tau_star, tau_c_s)
    n_arw = float(ad[i]) * math.sqrt(tau_star / shape)
    lo_q, hi_q = (1 - ci_level) / 2, (1 + ci_level) / 2
    lo = n_arw * math.sqrt(edf / chi2.ppf(hi_q, edf))
    hi = n_arw * math.sqrt(edf / chi2.ppf(lo_q, edf))
    keep = np.isin(np.round(t / tau0), np.round(taus_oct / tau0)) | (np.arange(t.size) == i)
    return AllanResult(t[keep], ad[keep], ade[keep], 60.0 * n_arw, (60.0 * lo, 60.0 * hi),
                       ci_level, tau_star, edf, ok, msg)


