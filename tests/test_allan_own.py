"""Our overlapping Allan deviation and Greenhall EDF against allantools (issue 23, item 7).

allantools is the independent reference (a test dependency only): the same estimator, τ
selection and error estimate on white, random-walk and flicker-like records of several lengths
and sampling rates, and the EDF of the white-FM overlapping Allan variance on a grid of (m, N)
that crosses every branch of Greenhall's algorithm. Properties (hypothesis): σ(c·y) = |c| σ(y),
a constant record has σ = 0, the error is σ/√n on the octave grid.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from beamgyro.noise.allan import allan_analysis, greenhall_edf_white_fm, overlapping_adev

allantools = pytest.importorskip("allantools")

RTOL = 1e-12


def _series(kind: str, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(n)
    if kind == "white":
        y = w
    elif kind == "random_walk":
        y = np.cumsum(w)
    else:  # flicker-like: white noise shaped by 1/√f
        f = np.arange(1, n // 2 + 2, dtype=float)
        y = np.fft.irfft(np.fft.rfft(w) / np.sqrt(f), n)
    return 0.5 + 2e-3 * y  # an offset: the mean is removed before the phase is formed


@pytest.mark.parametrize("kind", ["white", "random_walk", "flicker"])
@pytest.mark.parametrize("n", [16, 33, 1000, 4096, 50_001])
@pytest.mark.parametrize("fs", [1.0, 250.0, 37.3])
def test_oadev_matches_allantools_on_the_octave_grid(kind, n, fs):
    y = _series(kind, n, seed=n)
    t_ref, ad_ref, ade_ref, n_ref = allantools.oadev(y, rate=fs, data_type="freq",
                                                     taus="octave")
    t, ad, ade, ns = overlapping_adev(y, fs)
    np.testing.assert_array_equal(t, t_ref)
    np.testing.assert_array_equal(ns, n_ref)
    np.testing.assert_allclose(ad, ad_ref, rtol=RTOL, atol=0)
    np.testing.assert_allclose(ade, ade_ref, rtol=RTOL, atol=0)


@pytest.mark.parametrize("kind", ["white", "random_walk", "flicker"])
@pytest.mark.parametrize("n", [20, 777, 20_000])
def test_oadev_matches_allantools_on_given_taus(kind, n):
    """Rounding to whole samples, duplicates, τ beyond the record and τ < τ₀/2 dropped."""
    fs = 100.0
    y = _series(kind, n, seed=7 * n)
    taus = np.array([0.001, 0.01, 0.013, 0.0149, 0.05, 0.05, 0.3, 1.0, 2.5, n / fs / 2,
                     n / fs, 1e6]) [::-1]
    ref = allantools.oadev(y, rate=fs, data_type="freq", taus=taus)
    ours = overlapping_adev(y, fs, taus)
    np.testing.assert_array_equal(ours[0], ref[0])
    np.testing.assert_array_equal(ours[3], ref[3])
    for a, b in zip(ours[1:3], ref[1:3], strict=True):
        np.testing.assert_allclose(a, b, rtol=RTOL, atol=0)


def test_oadev_drops_leading_and_trailing_nans_like_allantools():
    y = _series("white", 500, seed=3)
    y[:3] = np.nan
    y[-2:] = np.nan
    ref = allantools.oadev(y, rate=10.0, data_type="freq", taus="octave")
    ours = overlapping_adev(y, 10.0)
    np.testing.assert_array_equal(ours[0], ref[0])
    np.testing.assert_allclose(ours[1], ref[1], rtol=RTOL, atol=0)


def test_oadev_rejects_bad_input():
    y = np.ones(10)
    with pytest.raises(ValueError, match="sample_rate_hz"):
        overlapping_adev(y, 0.0)
    with pytest.raises(ValueError, match="taus"):
        overlapping_adev(y, 1.0, "decade")
    with pytest.raises(ValueError, match="NaN"):
        overlapping_adev(np.full(5, np.nan), 1.0)
    with pytest.raises(ValueError, match="no τ"):
        overlapping_adev(y, 1.0, [100.0])


def _edf_grid() -> list[tuple[int, int]]:
    ms = [1, 2, 3, 7, 16, 33, 34, 50, 128, 1024]
    ns = [3, 4, 10, 67, 68, 101, 102, 150, 250, 1000, 4097, 10_000, 1_000_000]
    return [(m, n) for m in ms for n in ns if n >= 2 * m + 1]


@pytest.mark.parametrize(("m", "n"), _edf_grid())
def test_greenhall_edf_matches_allantools(m, n):
    """Every branch: the sum with F = m (3m ≤ 100) and F = ∞, Table 2's asymptote (r > 3) and
    the J_max = 100 sum (r ≤ 3)."""
    ref = allantools.edf_greenhall(alpha=0, d=2, m=m, N=n, overlapping=True, modified=False)
    assert greenhall_edf_white_fm(m, n) == pytest.approx(float(ref), rel=RTOL)


def test_greenhall_edf_rejects_too_short_records():
    with pytest.raises(ValueError, match="n ="):
        greenhall_edf_white_fm(4, 8)
    with pytest.raises(ValueError, match="m ="):
        greenhall_edf_white_fm(0, 8)


def test_allan_analysis_is_allantools_on_its_own_taus():
    """The ARW path: σ(τ) on the octave grid plus τ*, and the EDF at τ*, as allantools."""
    fs, n = 200.0, 30_000
    y = _series("white", n, seed=11)
    res = allan_analysis(y, fs, tau_c_s=0.05)
    t, ad, _, _ = allantools.oadev(y, rate=fs, data_type="freq", taus=res.tau_s)
    np.testing.assert_array_equal(res.tau_s, t)
    np.testing.assert_allclose(res.adev_deg_s, ad, rtol=RTOL, atol=0)
    m = int(round(res.tau_arw_s * fs))
    ref = allantools.edf_greenhall(alpha=0, d=2, m=m, N=n, overlapping=True, modified=False)
    assert res.edf == pytest.approx(float(ref), rel=RTOL)


_records = arrays(np.float64, st.integers(8, 400),
                  elements=st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False))


@settings(max_examples=60, deadline=None)
@given(_records, st.floats(1e-6, 1e6) | st.floats(-1e6, -1e-6), st.sampled_from([1.0, 48.0]))
def test_adev_scales_with_the_record(y, c, fs):
    t, ad, ade, n = overlapping_adev(y, fs)
    t2, ad2, _, _ = overlapping_adev(c * y, fs)
    np.testing.assert_array_equal(t, t2)
    # round-off of the phase (a cumulative sum of y.size terms) bounds the absolute error:
    # about eps · y.size · max|c y| on σ (a nearly constant record has σ at that level)
    atol = 1e-13 * y.size * abs(c) * np.max(np.abs(y))
    np.testing.assert_allclose(ad2, abs(c) * ad, rtol=1e-9, atol=atol)
    np.testing.assert_allclose(ade, ad / np.sqrt(n), rtol=1e-15, atol=0)
    assert np.array_equal(np.round(t * fs), 2.0 ** np.arange(t.size))
    assert np.all(y.size + 1 - 2 * np.round(t * fs) >= 2)


@settings(max_examples=60, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False), st.integers(3, 5000),
       st.sampled_from([1.0, 0.1, 1000.0]))
def test_a_constant_record_has_zero_allan_deviation(value, n, fs):
    _, ad, _, _ = overlapping_adev(np.full(n, value), fs)
    assert np.all(ad <= 1e-12 * max(1.0, abs(value)) * math.sqrt(n))
