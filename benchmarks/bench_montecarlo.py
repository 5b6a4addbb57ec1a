"""Benchmark of the fabrication-tolerance Monte Carlo (issue 12).

Run: ``python benchmarks/bench_montecarlo.py [--samples 10000] [--workers 2]
[--metrics mismatch,pull_in,pull_in_margin,arw] [--baseline 40]``.

Prints, measured in the same process:

* the baseline: a plain loop ``evaluate(apply_changes(base, changes))`` over the first
  ``--baseline`` designs (no engine, no dask) — designs per second;
* the sampler and the process model alone (``sample_tolerances``) for all designs;
* :func:`beamgyro.design.montecarlo.monte_carlo` of ``--samples`` designs on a
  LocalCluster of ``--workers`` processes (start-up included) — wall time, designs per
  second and the ratio to the baseline rate (parallel speed-up including overheads);
* the statistics (yield without spec, mismatch std) so a run can be checked.

The issue's target: 10,000 designs of the cheap metrics in under 5 minutes on 2 cores.
BLAS is single-threaded (as in the CLI) so that workers do not oversubscribe the cores.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--metrics", default="mismatch,pull_in,pull_in_margin,arw")
    ap.add_argument("--baseline", type=int, default=40)
    args = ap.parse_args()

    from beamgyro.design.fields import apply_changes
    from beamgyro.design.metrics import evaluate
    from beamgyro.design.montecarlo import DEFAULT_TOLERANCES, MonteCarloOptions, monte_carlo
    from beamgyro.design.process import sample_tolerances
    from beamgyro.device import Device

    base = Device.thesis()
    metrics = tuple(args.metrics.split(","))
    t0 = time.perf_counter()
    changes = sample_tolerances(base, list(DEFAULT_TOLERANCES), args.samples, seed=0)
    t_sample = time.perf_counter() - t0
    evaluate(apply_changes(base, changes[-1]), metrics)  # warm imports and caches
    t0 = time.perf_counter()
    for ch in changes[: args.baseline]:
        evaluate(apply_changes(base, ch), metrics)
    t_base = time.perf_counter() - t0
    rate_base = args.baseline / t_base
    print(f"metrics: {', '.join(metrics)}")
    print(f"sampler + process model, {args.samples} designs: {t_sample:.3f} s")
    print(f"baseline plain loop: {args.baseline} designs in {t_base:.2f} s = "
          f"{rate_base:.2f} designs/s ({1e3 / rate_base:.1f} ms per design)")

    t0 = time.perf_counter()
    res = monte_carlo(base, None, MonteCarloOptions(samples=args.samples, seed=0,
                                                    metrics=metrics),
                      workers=args.workers)
    t_mc = time.perf_counter() - t0
    rate = args.samples / t_mc
    print(f"monte_carlo, {args.samples} designs on {args.workers} workers: {t_mc:.1f} s = "
          f"{rate:.2f} designs/s; ratio to the plain loop {rate / rate_base:.2f}x "
          f"(ideal {args.workers}x)")
    extrap = 10_000 / rate
    print(f"10,000 designs at this rate: {extrap:.0f} s ({extrap / 60:.1f} min; target "
          "< 5 min)")
    print(f"yield (every metric computed): {res.yield_fraction:.4f}; mismatch std "
          f"{res.stats['mismatch'].std:.2f} Hz" if "mismatch" in res.stats else "")
    print(f"success: {res.success} ({res.message})")


if __name__ == "__main__":
    main()
