"""Benchmark of :func:`beamgyro.continuation.continue_branch` on the Duffing response curve.

Run: ``python benchmarks/bench_continuation.py``. Prints points per second and the share of
time spent inside the user callbacks (the rest is engine overhead).
"""

from __future__ import annotations

import time

import numpy as np

from beamgyro.continuation import continue_branch

ZETA, G, F = 0.05, 0.2, 0.3
C = 0.75 * G
_callback_time = [0.0]


def residual(u: np.ndarray, w: float) -> np.ndarray:
    t0 = time.perf_counter()
    A, B = u
    k = 1.0 - w * w + C * (A * A + B * B)
    out = np.array([k * A + 2 * ZETA * w * B - F, k * B - 2 * ZETA * w * A])
    _callback_time[0] += time.perf_counter() - t0
    return out


def jacobian(u: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray]:
    t0 = time.perf_counter()
    A, B = u
    k = 1.0 - w * w + C * (A * A + B * B)
    ju = np.array(
        [
            [k + 2 * C * A * A, 2 * ZETA * w + 2 * C * A * B],
            [2 * C * A * B - 2 * ZETA * w, k + 2 * C * B * B],
        ]
    )
    jp = np.array([-2 * w * A + 2 * ZETA * B, -2 * w * B - 2 * ZETA * A])
    _callback_time[0] += time.perf_counter() - t0
    return ju, jp


def stability(u: np.ndarray, w: float, ju: np.ndarray) -> np.ndarray:
    t0 = time.perf_counter()
    js = np.array([[ju[1, 0], ju[1, 1]], [-ju[0, 0], -ju[0, 1]]]) / (2 * w)
    out = np.linalg.eigvals(js)
    _callback_time[0] += time.perf_counter() - t0
    return out


def main() -> None:
    w0 = 0.5
    u0 = np.array([F / (1 - w0**2), 0.0])
    # ds_max chosen so that the branch 0.5 -> 2.0 has roughly 500 points
    for label, kw in [("analytic J", {"jacobian": jacobian}), ("finite-difference J", {})]:
        _callback_time[0] = 0.0
        t0 = time.perf_counter()
        r = continue_branch(residual, u0, w0, stability=stability, p_max=2.0, ds_max=0.015, **kw)
        dt = time.perf_counter() - t0
        print(
            f"{label:>20}: {r.n_points} points, {r.n_newton_iterations} Newton its, "
            f"{len(r.folds)} folds, {dt * 1e3:.1f} ms -> {r.n_points / dt:.0f} points/s; "
            f"callbacks {100 * _callback_time[0] / dt:.0f}% of the time ({r.message})"
        )


if __name__ == "__main__":
    main()
