"""Max and min of a sampled smooth signal by cubic Hermite refinement (the amplitudes of a
periodic orbit from its samples and their derivatives; shooting, harmonic balance and the
bifurcation families all use it)."""

from __future__ import annotations

import numpy as np

__all__ = ["hermite_extremes", "hermite_extremes_rows"]


def hermite_extremes(tau: np.ndarray, y: np.ndarray, dy: np.ndarray) -> tuple[float, float]:
    """Max and min of a sampled smooth signal y(τ) (with dy/dτ) by cubic Hermite refinement.

    Every interval's cubic Hermite interpolant is maximised/minimised in closed form (error
    O(h⁴) instead of the O(h²) of the samples alone). One signal of
    :func:`hermite_extremes_rows`.

    Parameters
    ----------
    tau : ndarray
        Sample times (increasing).
    y : ndarray
        The signal at ``tau``.
    dy : ndarray
        Its derivative dy/dτ at ``tau``.

    Returns
    -------
    tuple of float
        (max, min).
    """
    mx, mn = hermite_extremes_rows(tau, y, dy)
    return float(mx), float(mn)


def hermite_extremes_rows(tau: np.ndarray, y: np.ndarray, dy: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hermite_extremes` of every row of ``y`` at once.

    Element for element the same arithmetic as one row at a time (and a max of maxima is
    the max of the union), so each row's result is bit for bit its one-signal value.

    Parameters
    ----------
    tau : ndarray
        Sample times on the last axis, broadcasting against ``y``.
    y : ndarray
        Signals (..., k), samples on the last axis.
    dy : ndarray
        Their derivatives, shaped as ``y``.

    Returns
    -------
    tuple of ndarray
        (max, min), each of shape ``y.shape[:-1]``.
    """
    h = np.diff(tau, axis=-1)
    y0, y1 = y[..., :-1], y[..., 1:]
    m0, m1 = dy[..., :-1] * h, dy[..., 1:] * h
    # p(s) = a s³ + b s² + c s + d, s ∈ [0, 1]
    a = 2 * y0 - 2 * y1 + m0 + m1
    b = -3 * y0 + 3 * y1 - 2 * m0 - m1
    c = m0
    mx, mn = np.max(y, axis=-1), np.min(y, axis=-1)
    # stationary points: p'(s) = 3a s² + 2b s + c = 0, by the cancellation-free pair
    # s₁ = q/(3a), s₂ = c/q with q = −(b + sign(b) √(b² − 3ac)); the textbook
    # (−b ± √disc)/(3a) loses the root near −c/(2b) when |a| ≪ |b| (an extremum half-way
    # between two samples of a symmetric peak: 1.5e-5 instead of 4e-6 off at 33 samples)
    disc = b * b - 3 * a * c
    ok = disc >= 0
    q = -(b + np.copysign(np.sqrt(np.where(ok, disc, 0.0)), b))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for s in (q / (3 * a), c / q):
            good = ok & (s > 0) & (s < 1)
            val = np.where(good, ((a * s + b) * s + c) * s + y0, y0)
            mx = np.maximum(mx, np.max(val, axis=-1))
            mn = np.minimum(mn, np.min(val, axis=-1))
    return mx, mn

