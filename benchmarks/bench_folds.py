"""Benchmark: full fold locus (both folds + cusp) of the thesis device, perturbation and shooting.

Run: ``python benchmarks/bench_folds.py [--levels 8]``.

Ours: :func:`beamgyro.bifurcation.fold_locus` in (σ, V_AC) up to 4 × the onset of
multi-valuedness (1.71 V): the seed branch, the two-parameter continuation of the folds with the
minimally augmented system through the cusp, the cusp location, the amplitudes along the locus.

Baselines in the same process:

* the naive route without two-parameter continuation: one shooting frequency-response
  (:func:`beamgyro.shooting.frequency_response`, same engine and kernel) per V_AC level on a
  grid of ``--levels`` levels, reading the folds off each (it resolves the locus only at those
  levels and finds the cusp only to the grid spacing);
* the plain SciPy period map: ``solve_ivp`` (DOP853, rtol 1e-10) of ``rom.rhs`` over one forcing
  period, per call, to express our per-point cost in machine-independent units.

For reference, AUTO-07p takes about 14 s for a 358-point shooting-type fold locus of this model on
the 2-core machine; our time is also given extrapolated to 358 points.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from beamgyro.bifurcation import fold_locus
from beamgyro.device import Device
from beamgyro.rom.build import rom_at
from beamgyro.shooting import frequency_response


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--levels", type=int, default=8)
    args = ap.parse_args()
    rom = rom_at(Device.thesis())
    fold_locus(rom, "shooting", vac_max=0.3)  # compile / warm caches
    fold_locus(rom, "perturbation", vac_max=0.3)

    out = {}
    for m in ("perturbation", "shooting"):
        t = time.perf_counter()
        r = fold_locus(rom, m)
        out[m] = (time.perf_counter() - t, r)
        cusp = ", ".join(f"σ = {c.p1:.4f} Hz, V_AC = {c.p2:.6f} V" for c in r.cusps)
        print(f"{m:12s} fold locus: {out[m][0]:6.2f} s, {r.n_points} points, "
              f"{r.n_evaluations} evaluations, cusp {cusp}; {r.message}")

    # naive: one shooting frequency-response per V_AC level
    levels = np.linspace(0.4, 1.7, args.levels)
    t = time.perf_counter()
    naive_pts = 0
    for v in levels:
        fr = frequency_response(rom, vac=float(v), sigma_hz=(-450.0, 100.0))
        naive_pts += fr.n_points
    t_naive = time.perf_counter() - t

    # plain SciPy period map
    omega = float(rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] - 100.0))
    x0 = np.concatenate([rom.static_equilibrium_cached, np.zeros(2)])
    t = time.perf_counter()
    n_ivp = 10
    for _ in range(n_ivp):
        solve_ivp(rom.rhs, (0.0, 2 * math.pi / omega), x0, method="DOP853", rtol=1e-10,
                  atol=1e-12, args=(omega,))
    t_ivp = (time.perf_counter() - t) / n_ivp

    ts, rs = out["shooting"]
    per_point = ts / max(rs.n_points, 1)
    print(f"naive: {args.levels} shooting frequency-responses (V_AC levels 0.4..1.7 V): "
          f"{t_naive:.2f} s, {naive_pts} points -> locus at {args.levels} levels only")
    print(f"shooting locus / naive levels: {ts / t_naive:.2f}")
    print(f"shooting locus per point: {1e3 * per_point:.1f} ms = {per_point / t_ivp:.1f} plain "
          f"solve_ivp period maps ({1e3 * t_ivp:.2f} ms each)")
    print(f"shooting locus extrapolated to 358 points: {358 * per_point:.2f} s "
          f"(AUTO-07p reference: ~14 s)")
    tp, rp = out["perturbation"]
    print(f"perturbation locus: {tp:.2f} s ({tp / t_ivp:.0f} plain period maps)")


if __name__ == "__main__":
    main()
