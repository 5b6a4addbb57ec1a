"""Benchmark: the cost of one shooting branch point, Newton corrector against Broyden corrector.

Run: ``python benchmarks/bench_shooting_points.py [--vac 1.2] [--sigma -300 200] [--repeats 7]``.

The thesis branch (the device of ``Device.thesis()``, V_w = 10.731 V, V_v = 3 V, Ω = 18 °/s,
Q = 400) at V_AC = 1.2 V over σ ∈ [−300, 200] Hz, as :mod:`bench_shooting` sets it up, traced
by :func:`beamgyro.shooting.frequency_response` with ``corrector="newton"`` (the engine's
Newton: the variational equations at every iterate) and ``corrector="broyden"``
(:mod:`beamgyro.shooting.corrector`: a second-order predictor, Broyden updates of the
monodromy matrix with the state alone, one variational period at the converged point),
side by side in this process.

For each: the points, corrections (accepted, rejected, event samples), period integrations
with the variational equations, of the state alone, and stored trajectories (amplitudes) per
point, the rejected steps, and the time per point warm (the whole ``frequency_response``
call: continuation, multipliers, fold location, amplitudes) — the minimum and the median of
``--repeats`` calls, the two correctors interleaved so that a load change hits both alike —
and the ratio broyden / newton; also the process CPU time per point (less sensitive to a
loaded machine than the wall time). The load average (``os.getloadavg()``) is printed before and
after. Then the agreement of the two branches: the folds, and the points and multipliers where
the step sequences coincide (the same σ).

The counts come from one extra traced run (:func:`beamgyro.shooting.response.sweep_branches`
on a :class:`~beamgyro.shooting.flow.RomFlow`, whose ``counts`` tally its integrations, and
the trajectories of :meth:`RomFlow.trajectory` for the amplitudes); the timed calls are plain
``frequency_response`` calls.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from beamgyro.device import Device
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.shooting import frequency_response
from beamgyro.shooting.flow import RomData, RomFlow, shooting_options
from beamgyro.shooting.response import sweep_branches

CORRECTORS = ("newton", "broyden")


def traced(rom: ReducedOrderModel, vac: float, lo: float, hi: float, corrector: str
           ) -> dict[str, float]:
    """Counts of one branch sweep: points, corrections, rejected steps, integrations."""
    opts = shooting_options(corrector=corrector)
    data = RomData(rom, opts.contact)
    flow = RomFlow(data, "sigma_hz", vac, opts)
    bw = data.f_q / rom.device.operation.quality_factor_drive
    branches, _ = sweep_branches(flow, lo, hi, opts, bw, 0.02, 0.08, None, True)
    for br in branches:  # the amplitudes, as frequency_response computes them
        for x, p in zip(br.state, br.parameter, strict=True):
            flow.trajectory(x, float(p), flow.n_steps + 1)
    c = [br.continuation for br in branches]
    return {"points": sum(br.n_points for br in branches),
            "corrections": sum(r.n_corrections for r in c),
            "rejected": sum(r.n_rejected for r in c),
            "iterations": sum(r.n_newton_iterations for r in c),
            **flow.counts}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--vac", type=float, default=1.2)
    ap.add_argument("--sigma", type=float, nargs=2, default=(-300.0, 200.0))
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    lo, hi = args.sigma
    rom = ReducedOrderModel.from_device(Device.thesis())
    load0 = os.getloadavg()
    results = {c: frequency_response(rom, args.vac, (lo, hi), corrector=c)
               for c in CORRECTORS}  # warm-up (the numba kernels)
    times: dict[str, list[float]] = {c: [] for c in CORRECTORS}
    cpu: dict[str, list[float]] = {c: [] for c in CORRECTORS}
    for _ in range(args.repeats):
        for c in CORRECTORS:
            t0, c0 = time.perf_counter(), time.process_time()
            results[c] = frequency_response(rom, args.vac, (lo, hi), corrector=c)
            times[c].append(time.perf_counter() - t0)
            cpu[c].append(time.process_time() - c0)
    load1 = os.getloadavg()
    counts = {c: traced(rom, args.vac, lo, hi, c) for c in CORRECTORS}

    print(f"thesis branch: V_AC = {args.vac:g} V, σ ∈ [{lo:g}, {hi:g}] Hz; load average "
          f"before {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f}, after "
          f"{load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} ({os.cpu_count()} CPUs)")
    head = f"{'':34s}" + "".join(f"{c:>12s}" for c in CORRECTORS) + f"{'ratio':>10s}"
    print(head)

    def row(label: str, vals: list[float], fmt: str = "{:12.2f}") -> None:
        ratio = vals[1] / vals[0] if vals[0] else float("nan")
        print(f"{label:34s}" + "".join(fmt.format(v) for v in vals) + f"{ratio:10.3f}")

    pts = [counts[c]["points"] for c in CORRECTORS]
    row("points", pts, "{:12.0f}")
    for key, label in (("corrections", "corrections / point"),
                       ("iterations", "corrector iterations / point"),
                       ("variational", "variational periods / point"),
                       ("state", "state-only periods / point"),
                       ("trajectory", "stored trajectories / point")):
        row(label, [counts[c][key] / counts[c]["points"] for c in CORRECTORS])
    row("rejected steps", [counts[c]["rejected"] for c in CORRECTORS], "{:12.0f}")
    n = [results[c].n_points for c in CORRECTORS]
    row("time / point, min [ms]", [1e3 * min(times[c]) / k for c, k in zip(CORRECTORS, n,
                                                                          strict=True)],
        "{:12.3f}")
    row("time / point, median [ms]", [1e3 * statistics.median(times[c]) / k
                                      for c, k in zip(CORRECTORS, n, strict=True)], "{:12.3f}")
    row("CPU time / point, min [ms]", [1e3 * min(cpu[c]) / k for c, k in zip(CORRECTORS, n,
                                                                             strict=True)],
        "{:12.3f}")
    row("time / branch, min [s]", [min(times[c]) for c in CORRECTORS], "{:12.4f}")

    a, b = (results[c] for c in CORRECTORS)
    print("folds:", "; ".join(f"{c}: " + ", ".join(
        f"σ = {f.parameter:.9f} Hz, w_c = {f.drive_amplitude:.9f}" for f in results[c].folds)
        for c in CORRECTORS))
    for i, (ba, bb) in enumerate(zip(a.branches, b.branches, strict=False)):
        common, ia, ib = np.intersect1d(np.round(ba.parameter, 7), np.round(bb.parameter, 7),
                                        return_indices=True)
        if not common.size:
            continue
        dx = np.max(np.abs(ba.extra["state"][ia] - bb.extra["state"][ib]))
        da = np.max(np.abs(ba.drive_amplitude[ia] - bb.drive_amplitude[ib]))
        mu_a = ba.extra["multipliers_real"][ia] + 1j * ba.extra["multipliers_imag"][ia]
        mu_b = bb.extra["multipliers_real"][ib] + 1j * bb.extra["multipliers_imag"][ib]
        print(f"branch {i}: {ba.parameter.size} / {bb.parameter.size} points, {common.size} at "
              f"the same σ: max |Δx| = {dx:.1e}, max |Δ drive amplitude| = {da:.1e}, "
              f"max |Δμ| = {np.max(np.abs(mu_a - mu_b)):.1e}, same stability: "
              f"{bool(np.array_equal(ba.stable[ia], bb.stable[ib]))}")


if __name__ == "__main__":
    main()
