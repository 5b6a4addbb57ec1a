"""Allan deviation of a rate record and the angle random walk read from it (IEEE Std 952).

The overlapping Allan deviation (:func:`overlapping_adev`) and the equivalent degrees of
freedom of its white-rate-noise estimate (:func:`greenhall_edf_white_fm`) are computed here,
vectorised over the samples (cumulative sums), with the conventions of allantools
(``oadev``, ``edf_greenhall(alpha=0, d=2, overlapping=True)``), which stays an independent
reference in the tests (tests/test_allan_own.py) but is not a run-time requirement.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from beamgyro._core.result import Result
from beamgyro.noise.labels import to_dataset
from beamgyro.noise.linear import _jsonable


@dataclass(frozen=True, eq=False, repr=False)
class AllanResult(Result):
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


def overlapping_adev(rate: np.ndarray, sample_rate_hz: float,
                     taus: str | np.ndarray | list[float] = "octave"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Overlapping Allan deviation of a record of block-averaged rate (frequency) samples.

    σ²(m τ₀) = Σₙ (x_{n+2m} − 2x_{n+m} + x_n)² / (2 (m τ₀)² (P − 2m)) over the phase
    x = τ₀ · cumsum(y − mean y) with a leading 0 (P = len(y) + 1 points; NIST SP 1065
    eq. 11), for every averaging factor m. The same estimator, τ selection and error as
    allantools' ``oadev(y, rate, data_type="freq", taus=...)``:

    * ``taus="octave"``: m = 1, 2, 4, ..., 2^⌊log₂ P⌋; an array: m = round(τ · rate);
    * m is kept when 0 < m < P and P − 2m ≥ 2 (at least two second differences), sorted
      and without duplicates; the τ returned is m / rate;
    * the 1-σ error is σ/√(P − 2m) (allantools' ``ade``);
    * leading and trailing NaNs are dropped, the mean ignores NaNs (inner NaNs propagate).

    Parameters
    ----------
    rate : ndarray
        Rate samples (any unit; block averages spaced 1/sample_rate_hz).
    sample_rate_hz : float
        Sampling rate [Hz] (> 0).
    taus : "octave" or array of float, optional
        Averaging times [s] (rounded to whole samples), or "octave".

    Returns
    -------
    tau_s : ndarray
        τ [s] (m / rate).
    adev : ndarray
        σ(τ) [unit of ``rate``].
    adev_err : ndarray
        Its 1-σ error σ/√n.
    n : ndarray
        The number of second differences P − 2m behind each value (float, as allantools).

    Raises
    ------
    ValueError
        On a non-positive or non-finite rate, an unknown ``taus`` keyword, a record with no
        finite sample, or when no τ is left.
    """
    fs = float(sample_rate_hz)
    if not math.isfinite(fs) or fs <= 0.0:
        raise ValueError(f"sample_rate_hz = {sample_rate_hz!r}: must be a finite number > 0")
    y = np.asarray(rate, dtype=float).ravel()
    finite = np.flatnonzero(~np.isnan(y))
    if finite.size == 0:
        raise ValueError("rate: no sample that is not NaN")
    y = y[finite[0]:finite[-1] + 1]
    # phase x_n = τ₀ Σ_{k<n} (y_k − ȳ), x_0 = 0 (the mean first: no round-off from a large
    # offset; allantools' frequency2phase)
    phase = np.concatenate(([0.0], np.cumsum(y - np.nanmean(y)) * (1.0 / fs)))
    p = phase.size
    if isinstance(taus, str):
        if taus != "octave":
            raise ValueError(f"taus = {taus!r}: must be 'octave' or an array of τ [s]")
        m = 2.0 ** np.arange(int(math.floor(math.log2(p))) + 1)
    else:
        m = np.round(np.atleast_1d(np.asarray(taus, dtype=float)).ravel() * fs)
        m = np.unique(m[(m > 0) & (m < p)])
    m = m[p - 2 * m >= 2]
    if m.size == 0:
        raise ValueError(f"rate: {y.size} samples leave no τ with two second differences")
    dev = np.empty(m.size)
    for i, mj in enumerate(m.astype(np.int64)):  # one vectorised pass per τ (not per sample)
        d = phase[2 * mj:] - 2 * phase[mj:p - mj] + phase[:p - 2 * mj]
        dev[i] = np.sqrt(np.sum(d * d) / (2.0 * d.size)) / mj * fs
    n = p - 2 * m
    return m / fs, dev, dev / np.sqrt(n), n


#: Greenhall's J_max: above it the EDF sum is replaced by its asymptotic form
_GREENHALL_J_MAX = 100


def _greenhall_sz_white_fm(t: np.ndarray, f: float) -> np.ndarray:
    """Greenhall's s_z(t) (2004, eqs. 7-9) for white FM (α = 0) and the Allan variance
    (d = 2): the fourth central difference (1, −4, 6, −4, 1) of s_x(t), with
    s_x(t) = F² (2 s_w(t) − s_w(t − 1/F) − s_w(t + 1/F)), s_w(t) = |t|³ (F = ∞: −|t|)."""
    def sx(u: np.ndarray) -> np.ndarray:
        if math.isinf(f):
            return -np.abs(u)
        h = 1.0 / f
        return f * f * (2.0 * np.abs(u) ** 3 - np.abs(u - h) ** 3 - np.abs(u + h) ** 3)

    return (6.0 * sx(t) - 4.0 * sx(t - 1.0) - 4.0 * sx(t + 1.0) + sx(t - 2.0)
            + sx(t + 2.0))


def _greenhall_basic_sum(j: float, big_m: float, s: float, f: float) -> float:
    """Greenhall's basic sum (2004, eq. 10) for white FM and the Allan variance."""
    k = np.arange(1, int(j), dtype=float)
    sz = _greenhall_sz_white_fm(np.concatenate(([0.0, j / s], k / s)), f)
    return float(sz[0] ** 2 + (1.0 - j / big_m) * sz[1] ** 2
                 + np.sum(2.0 * (1.0 - k / big_m) * sz[2:] ** 2))


def greenhall_edf_white_fm(m: int, n: int) -> float:
    """Equivalent degrees of freedom of the overlapping Allan variance, white FM noise.

    Greenhall & Riley's algorithm (C. A. Greenhall, "Uncertainty of stability variances
    based on finite differences", 2004), the case of an unmodified variance with α ≤ 0
    (allantools' ``edf_greenhall(alpha=0, d=2, m, N, overlapping=True, modified=False)``):
    with M = N − 2m estimator terms, J = min(M, 3m) and r = M/m,

    * J ≤ 100: 1/edf = BasicSum(J, M, S=m, F)/(M s_z(0)²), F = m when 3m ≤ 100, else ∞;
    * r > 3: 1/edf = (2/3 − 1/(3r))/r (Greenhall's Table 2, α = 0, d = 2);
    * otherwise the sum with J = M = 100, S = 100/r and F = ∞.

    Parameters
    ----------
    m : int
        Averaging factor (τ = m τ₀, ≥ 1).
    n : int
        Length N of the record as allantools takes it (≥ 2m + 1).

    Returns
    -------
    float
        The EDF (for χ² confidence intervals of σ²(τ)).
    """
    if isinstance(m, bool) or int(m) != m or m < 1:
        raise ValueError(f"m = {m!r}: must be an integer >= 1")
    if isinstance(n, bool) or int(n) != n or n < 2 * m + 1:
        raise ValueError(f"n = {n!r}: must be an integer >= 2 m + 1 = {2 * int(m) + 1}")
    m, n = int(m), int(n)
    big_m = float(n - 2 * m)          # 1 + ⌊S (N − L)/m⌋, L = m/F + m d = 1 + 2m, S = m
    j = min(big_m, 3.0 * m)           # (d + 1) S
    r = big_m / m
    if j <= _GREENHALL_J_MAX:
        f = float(m) if 3 * m <= _GREENHALL_J_MAX else math.inf
        inv = (_greenhall_basic_sum(j, big_m, float(m), f)
               / (_greenhall_sz_white_fm(np.zeros(1), f)[0] ** 2 * big_m))
    elif r > 3.0:
        inv = (1.0 / r) * (2.0 / 3.0 - (1.0 / 3.0) / r)
    else:
        jm = float(_GREENHALL_J_MAX)
        inv = (_greenhall_basic_sum(jm, jm, jm / r, math.inf)
               / (_greenhall_sz_white_fm(np.zeros(1), math.inf)[0] ** 2 * jm))
    return 1.0 / inv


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
    """Allan deviation (:func:`overlapping_adev`, octave τ) and the angle random walk.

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
    t, ad, ade, _ = overlapping_adev(y, sample_rate_hz, taus)
    i = int(np.argmin(np.abs(t - m_star * tau0)))
    tau_star = float(t[i])
    edf = greenhall_edf_white_fm(int(round(tau_star / tau0)), n)
    shape = envelope_shape(tau_star, tau_c_s)
    n_arw = float(ad[i]) * math.sqrt(tau_star / shape)
    lo_q, hi_q = (1 - ci_level) / 2, (1 + ci_level) / 2
    lo = n_arw * math.sqrt(edf / chi2.ppf(hi_q, edf))
    hi = n_arw * math.sqrt(edf / chi2.ppf(lo_q, edf))
    keep = np.isin(np.round(t / tau0), np.round(taus_oct / tau0)) | (np.arange(t.size) == i)
    return AllanResult(t[keep], ad[keep], ade[keep], 60.0 * n_arw, (60.0 * lo, 60.0 * hi),
                       ci_level, tau_star, edf, ok, msg)


