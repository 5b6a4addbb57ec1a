"""Benchmark: shooting frequency-response branch with Floquet multipliers vs a plain SciPy baseline.

Run: ``python benchmarks/bench_shooting.py [--vac 1.2] [--baseline-points 8]``.

Ours: :func:`beamgyro.shooting.frequency_response` on the thesis device (V_w = 10.731 V,
V_v = 3 V, Ω = 18 °/s, Q = 400) at V_AC = 1.2 V over σ ∈ [−300, 200] Hz — a branch through both
cyclic folds (≥ 200 points, each with its 4 Floquet multipliers; compiled variational
integration, pseudo-arclength continuation).

Baseline (same run, same model): what one writes with plain SciPy — ``solve_ivp`` (DOP853,
rtol 1e-10) on ``rom.rhs`` for the period map, ``scipy.optimize.fsolve`` on Φ_T(x) − x, a
forward-finite-difference monodromy matrix (4 extra integrations) for the multipliers, and
naive parameter stepping in σ (previous orbit as the guess; it cannot pass a fold). It is timed
on ``--baseline-points`` points of the same branch (the upper branch from σ = 200 Hz, same σ
spacing as ours) and extrapolated per point to our point count. Both solutions are compared at
those points.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from beamgyro.device import Device
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.shooting import frequency_response, linear_orbit


def baseline_point(rom: ReducedOrderModel, omega: float, x0: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, int]:
    """Plain SciPy: fsolve on the period map + finite-difference monodromy multipliers."""
    period = 2 * math.pi / omega
    nfev = [0]

    def phi(x: np.ndarray) -> np.ndarray:
        nfev[0] += 1
        sol = solve_ivp(rom.rhs, (0.0, period), x, method="DOP853", rtol=1e-10, atol=1e-12,
                        args=(omega,))
        return sol.y[:, -1]

    x = fsolve(lambda z: phi(z) - z, x0, xtol=1e-10)
    base = phi(x)
    mono = np.empty((4, 4))
    for k in range(4):
        h = 1e-7 * max(1.0, abs(x[k]))
        xp = x.copy()
        xp[k] += h
        mono[:, k] = (phi(xp) - base) / h
    return x, np.linalg.eigvals(mono), nfev[0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--vac", type=float, default=1.2)
    ap.add_argument("--baseline-points", type=int, default=8)
    args = ap.parse_args()

    rom = ReducedOrderModel.from_device(Device.thesis())
    fq = rom.effective_frequencies_hz()[0]

    t0 = time.perf_counter()
    first = frequency_response(rom, args.vac, (-300.0, 200.0))
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = frequency_response(rom, args.vac, (-300.0, 200.0))
    t_ours = time.perf_counter() - t0
    n = res.n_points
    mu_ok = all(b.multipliers_abs_max is not None and len(b.multipliers_abs_max) == len(
        b.parameter) for b in res.branches)
    print(f"ours: {n} points, {len(res.folds)} cyclic folds "
          f"({', '.join(f'{f.parameter:.3f} Hz' for f in res.folds)}), multipliers at every "
          f"point: {mu_ok}")
    print(f"ours: {t_ours:.3f} s warm ({1e3 * t_ours / n:.2f} ms/point); first call in this "
          f"process {t_first:.3f} s (includes loading the cached numba kernel, or compiling it "
          f"on a fresh install); {first.n_points} points")

    # baseline on the first points of branch 0 (from σ = 200 Hz downwards, same spacing)
    b0 = res.branches[0]
    m = min(args.baseline_points, len(b0.parameter))
    sig = b0.parameter[:m]
    states = b0.extra["state"][:m]
    x = linear_orbit(rom, float(sig[0]), args.vac)[0]
    rom_v = rom.with_operation(drive_ac=args.vac)
    errs, merr, nfevs = [], [], []
    t0 = time.perf_counter()
    for i, s in enumerate(sig):
        x, mu, nf = baseline_point(rom_v, rom.groups.nondim_from_hz(fq + s), x)
        nfevs.append(nf)
        errs.append(float(np.max(np.abs(x - states[i]))))
        mu_ours = b0.extra["multipliers_real"][i] + 1j * b0.extra["multipliers_imag"][i]
        merr.append(float(abs(np.max(np.abs(mu)) - np.max(np.abs(mu_ours)))))
    t_base = time.perf_counter() - t0
    per_point = t_base / m
    extrap = per_point * n
    print(f"baseline: {m} points in {t_base:.2f} s ({1e3 * per_point:.1f} ms/point, "
          f"{np.mean(nfevs):.0f} period integrations/point) -> extrapolated to {n} points: "
          f"{extrap:.1f} s")
    print(f"agreement at those points: max |x_ours − x_baseline| = {max(errs):.2e}, "
          f"max ||μ|max difference| = {max(merr):.2e}")
    print(f"speed-up: {extrap / t_ours:.0f}x (target >= 20x); ours under 30 s: {t_ours < 30}")
    print("note: the baseline cannot pass the folds (naive stepping); ours traces the whole "
          "branch through them and locates them.")


if __name__ == "__main__":
    main()
