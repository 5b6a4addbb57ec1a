"""Benchmark of the design engine (issue 12): cheap-metric cost, dask scaling, a 10k batch.

Prints, all measured in this process / run (timings on a shared machine are noisy; the
ratios are what to read):

1. per-design cost of each cheap metric alone (fresh designs, serial) and of the whole cheap
   set; the frequency scan with the scalar determinant against the numpy.linalg.det one it
   replaced (the plain baseline);
2. designs/s of the cheap set: a plain ``for`` loop over :func:`evaluate` (baseline), the
   engine with ``scheduler="synchronous"``, and a LocalCluster of 1 and 2 worker processes
   (start-up timed apart); the scaling efficiency rate(2) / (2 rate(1));
3. a Monte-Carlo-like batch of ``--designs`` (default 10,000) random designs (beam width and
   thickness, Young's modulus, gaps; normal, seeded) of the cheap metrics on ``--workers``
   (default 2) against the issue's 5-minute target.

Run: ``PYTHONPATH=src python benchmarks/bench_design.py [--designs 10000] [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _designs(n: int, seed: int) -> list[dict[str, float]]:
    import numpy as np

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({
            "beam.width": 10e-6 * (1 + 0.01 * rng.standard_normal()),
            "beam.thickness": 10e-6 * (1 + 0.01 * rng.standard_normal()),
            "material.youngs_modulus": 169e9 * (1 + 0.01 * rng.standard_normal()),
            "electrodes.drive_gap": 2e-6 * (1 + 0.02 * rng.standard_normal()),
            "electrodes.sense_gap": 2e-6 * (1 + 0.02 * rng.standard_normal()),
        })
    return out


def per_metric(n: int) -> None:
    from beamgyro.design import CHEAP, apply_changes, evaluate
    from beamgyro.device import Device

    base = Device.thesis()
    evaluate(base)  # imports, first build
    print(f"1. per-design cost, serial, {n} fresh designs per metric [ms]")
    total = 0.0
    for k, m in enumerate(CHEAP):
        devs = [apply_changes(base, d) for d in _designs(n, 100 + k)]
        t = time.perf_counter()
        for dev in devs:
            evaluate(dev, [m])
        ms = (time.perf_counter() - t) / n * 1e3
        total += ms
        print(f"   {m:<22s} {ms:8.2f}")
    devs = [apply_changes(base, d) for d in _designs(n, 99)]
    t = time.perf_counter()
    for dev in devs:
        evaluate(dev)
    ms_all = (time.perf_counter() - t) / n * 1e3
    print(f"   {'all cheap (shared)':<22s} {ms_all:8.2f}   (sum of the metrics alone "
          f"{total:.2f}: intermediate results are shared)")
    # the frequency scan: scalar determinant vs the numpy.linalg.det baseline
    import numpy as np

    from beamgyro.structure import modes

    fast = modes._boundary_det

    def slow(omega, ax, groups, k_e):
        return float(np.linalg.det(modes._boundary_matrix(omega, ax, groups, k_e)))

    reps = max(5, n // 2)
    t = time.perf_counter()
    for _ in range(reps):
        a = modes.natural_frequencies(base, "drive", 1, 10.731).frequencies_hz[0]
    t_fast = (time.perf_counter() - t) / reps
    modes._boundary_det = slow
    try:
        t = time.perf_counter()
        for _ in range(reps):
            b = modes.natural_frequencies(base, "drive", 1, 10.731).frequencies_hz[0]
        t_slow = (time.perf_counter() - t) / reps
    finally:
        modes._boundary_det = fast
    print(f"   natural_frequencies: scalar det {t_fast * 1e3:.2f} ms, numpy det (baseline) "
          f"{t_slow * 1e3:.2f} ms: {t_slow / t_fast:.1f}x; same value: {a == b}")


def throughput(n: int) -> None:
    import numpy as np
    import xarray  # noqa: F401 - imported before the clocks start (the engine returns one)

    from beamgyro.design import apply_changes, evaluate, run_designs
    from beamgyro.design.engine import _client
    from beamgyro.device import Device

    base = Device.thesis()
    designs = _designs(n, 7)
    print(f"2. throughput of the cheap metrics, {n} designs")
    t = time.perf_counter()
    for d in designs:
        evaluate(apply_changes(base, d))
    plain = n / (time.perf_counter() - t)
    print(f"   plain for-loop (baseline)      {plain:8.1f} designs/s")
    t = time.perf_counter()
    ref = run_designs(base, designs, scheduler="synchronous")
    sync = n / (time.perf_counter() - t)
    print(f"   engine, synchronous            {sync:8.1f} designs/s  ({sync / plain:.2f}x plain)")
    rates = {}
    for w in (1, 2):
        t = time.perf_counter()
        client, closers = _client(None, w)
        client.run(lambda: bool(__import__("beamgyro.design.engine")))  # warm the imports
        run_designs(base, _designs(4 * w, 3), scheduler=client, chunk=1)  # first builds
        start = time.perf_counter() - t
        t = time.perf_counter()
        ds = run_designs(base, designs, scheduler=client)
        rates[w] = n / (time.perf_counter() - t)
        for c in closers:
            c.close()
        same = all(np.array_equal(ds[m].values, ref[m].values, equal_nan=True)
                   for m in ref.attrs["metrics"].split(","))
        print(f"   LocalCluster, {w} worker(s)     {rates[w]:8.1f} designs/s  "
              f"({rates[w] / plain:.2f}x plain; start-up {start:.1f} s; same values: {same})")
    eff = rates[2] / (2 * rates[1])
    print(f"   scaling efficiency 2 workers: {eff:.2f} (rate(2) / 2 rate(1); {os.cpu_count()} "
          "cores, shared)")


def batch(n: int, workers: int) -> None:
    from beamgyro.design import run_designs
    from beamgyro.device import Device

    print(f"3. Monte-Carlo-like batch: {n} random designs, cheap metrics, {workers} workers")
    t = time.perf_counter()
    ds = run_designs(Device.thesis(), _designs(n, 2026), workers=workers)
    wall = time.perf_counter() - t
    print(f"   wall time {wall:.1f} s including cluster start-up ({n / wall:.1f} designs/s); "
          f"target < 300 s: {'met' if wall < 300 else 'NOT met'}; failed designs "
          f"{ds.attrs['n_failed']} (e.g. not tunable)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=10_000, help="size of the batch (3.)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    args = ap.parse_args()
    per_metric(5 if args.quick else 20)
    throughput(40 if args.quick else 400)
    batch(200 if args.quick else args.designs, args.workers)


if __name__ == "__main__":
    main()
