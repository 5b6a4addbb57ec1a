"""Benchmark of the multiple-scales frequency-response on the thesis device.

Run: ``python benchmarks/bench_perturbation.py``. Prints the first-call time (once per process:
the slow-flow code loaded from the generated-code disk cache, or derived with sympy and
lambdified when the cache is cold; ``BEAMGYRO_NO_CACHE=1`` forces the derivation), the warm time
of a full frequency-response with both folds (V_AC = 1.2 V: all branches, stability, folds
located, amplitudes of the second-order solution) and, measured in the same run, a plain SciPy
baseline: ``scipy.optimize.fsolve`` on the same slow flow over a σ grid with the same number of
points, each solve started from the previous solution (natural-parameter continuation). The
baseline cannot pass the folds: it jumps and misses the unstable branch, so it does strictly
less work per point.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from scipy.optimize import fsolve

from beamgyro.device import Device
from beamgyro.perturbation import frequency_response, slow_flow
from beamgyro.perturbation.derivation import _compiled, derive_rom_slow_flow
from beamgyro.rom.reduced import ReducedOrderModel


def main() -> None:
    t0 = time.perf_counter()
    rom = ReducedOrderModel.from_device(Device.thesis())
    t_rom = time.perf_counter() - t0
    derive_rom_slow_flow.cache_clear()
    _compiled.cache_clear()
    t0 = time.perf_counter()
    first = frequency_response(rom, vac=1.2)
    t_cold = time.perf_counter() - t0

    times, res = [], first
    for _ in range(7):
        t0 = time.perf_counter()
        res = frequency_response(rom, vac=1.2)
        times.append(time.perf_counter() - t0)
    t_warm = statistics.median(times)
    lo = min(float(b.parameter.min()) for b in res.branches)
    hi = max(float(b.parameter.max()) for b in res.branches)

    # baseline: fsolve on a grid with as many points, previous solution as the guess
    sf = slow_flow(rom, vac=1.2)
    grid = np.linspace(lo, hi, res.n_points)
    base = []
    for _ in range(7):
        t0 = time.perf_counter()
        u = sf.steady_states(lo)[0].u
        sols = []
        for s in grid:
            u = fsolve(sf.cartesian, u, args=(float(s),), fprime=sf.jacobian, xtol=1e-11)
            sols.append(u)
        amps = sf.amplitudes(np.array(sols))
        base.append(time.perf_counter() - t0)
    t_base = statistics.median(base)

    print(f"ROM build (not part of the response):           {t_rom:8.3f} s")
    print(f"first frequency-response (code cache + run):      {t_cold:8.3f} s")
    print(f"warm frequency-response, V_AC = 1.2 V:          {t_warm:8.3f} s "
          f"({res.n_points} points, {len(res.branches)} branch(es), {len(res.folds)} folds at "
          + ", ".join(f"{f.parameter:.3f} Hz" for f in res.folds) + ")")
    print(f"baseline fsolve on a {res.n_points}-point σ grid:        {t_base:8.3f} s "
          f"(no unstable branch, no folds; peak {amps['drive_amplitude'].max():.3f} gap)")
    print(f"ratio warm / baseline:                          {t_warm / t_base:8.2f}")
    print(f"target: warm < 1 s -> {'met' if t_warm < 1.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
