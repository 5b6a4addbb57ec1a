"""Stability of a branch point from its eigenvalues or Floquet multipliers.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=32)
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(m, 1)


def _normalized_product(v: np.ndarray) -> float:
    """Real part of ``prod(v_k / (1 + |v_k|))``: same sign as ``prod(v)``, no overflow."""
    if v.size == 0:
        return 1.0
    return float(np.real(np.prod(v / (1.0 + np.abs(v)))))


def _stability_info(eig: np.ndarray, kind: str) -> tuple[bool, int, np.ndarray]:
    """Return ``(stable, n_unstable, test_values)`` for one point.

    Test values, continuous kind: ``[prod(lambda), prod_{i<j}(lambda_i + lambda_j)]``;
    discrete kind: ``[prod(mu - 1), prod(mu + 1), prod_{i<j}(mu_i mu_j - 1)]``
    (all normalised, real).
    """
    lam = np.asarray(eig, dtype=complex).ravel()
    m = lam.size
    if m >= 2:
        i, j = _pairs(m)
    if kind == "continuous":
        re = lam.real
        stable = bool(np.all(re < 0.0))
        n_unstable = int(np.count_nonzero(re > 0.0))
        bialt = _normalized_product(lam[i] + lam[j]) if m >= 2 else 1.0
        tests = np.array([_normalized_product(lam), bialt])
    else:
        mod = np.abs(lam)
        stable = bool(np.all(mod < 1.0))
        n_unstable = int(np.count_nonzero(mod > 1.0))
        ns = _normalized_product(lam[i] * lam[j] - 1.0) if m >= 2 else 1.0
        tests = np.array([_normalized_product(lam - 1.0), _normalized_product(lam + 1.0), ns])
    return stable, n_unstable, tests


# --------------------------------------------------------------------------------------
# core numerical machinery
# --------------------------------------------------------------------------------------
