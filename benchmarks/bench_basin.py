"""Benchmark of :func:`beamgyro.dynamics.basin` (compiled, batched) against per-trajectory
:func:`scipy.integrate.solve_ivp`, measured in the same run.

Run: ``python benchmarks/bench_basin.py [--grid 200] [--cycles 100] [--sample 40]``
(``NUMBA_NUM_THREADS=2`` for the 2-core figure). The thesis device in the damped-forced case
of Fig. 5.10 (V_AC = 0.3 V, σ = 500 Hz, Q = 400), the default window around the unforced
separatrix. Both integrators use the same tolerances (rtol 1e-7, atol 1e-10), integrate each
trajectory for up to ``--cycles`` forcing periods and stop it at contact. The baseline is
timed on a random sample of grid points and extrapolated to the whole grid; two baselines:
``rom.rhs`` (the model's own right-hand side) and a lean NumPy right-hand side.
``--resume-check`` also interrupts a run at half the rows (KeyboardInterrupt from the progress
callback) and resumes it from its checkpoint, checking that no finished row is lost.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from beamgyro import dynamics as dy
from beamgyro.device import Device
from beamgyro.rom.reduced import ReducedOrderModel


def lean_rhs(rom: ReducedOrderModel):
    """Plain NumPy right-hand side (single mode per axis), the fairest per-trajectory baseline."""
    minv = np.linalg.inv(rom.mass)
    dg = rom.damping + rom.rate_hat * rom.gyroscopic
    k = rom.rate_stiffness()
    bw, bv = rom.coefficients["beta_drive"], rom.coefficients["beta_sense"]
    g, c = float(rom.gamma[0]), float(rom.chi[0])
    vdc, vac, vv = rom.drive_dc, rom.drive_ac, rom.sense_dc

    def f(t: float, x: np.ndarray, om: float) -> np.ndarray:
        vw = vdc + vac * math.cos(om * t)
        force = np.array([bw * vw * vw * g / (1 - g * x[0]) ** 2,
                          bv * vv * vv * c / (1 - c * x[1]) ** 2])
        return np.concatenate([x[2:], minv @ (force - dg @ x[2:] - k @ x[:2])])

    return f


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", type=int, default=200)
    ap.add_argument("--cycles", type=int, default=100)
    ap.add_argument("--sample", type=int, default=40)
    ap.add_argument("--vac", type=float, default=0.3)
    ap.add_argument("--sigma", type=float, default=500.0)
    ap.add_argument("--resume-check", action="store_true")
    args = ap.parse_args()
    import numba

    rom = ReducedOrderModel.from_device(Device.thesis())
    rtol, atol = 1e-7, 1e-10
    # warm-up: compile (cached on disk afterwards) and find the attractors once
    t0 = time.perf_counter()
    atts = dy.find_attractors(rom, args.vac, args.sigma)
    dy.basin(rom, args.vac, args.sigma, grid=4, cycles=2, attractors=atts)
    t_setup = time.perf_counter() - t0
    print(f"threads: {numba.get_num_threads()}, setup (compile/cache + attractors): "
          f"{t_setup:.1f} s, attractors: {[round(a.drive_amplitude, 4) for a in atts]}")

    t0 = time.perf_counter()
    res = dy.basin(rom, args.vac, args.sigma, grid=args.grid, cycles=args.cycles,
                   attractors=atts, rtol=rtol, atol=atol)
    t_fast = time.perf_counter() - t0
    n = args.grid * args.grid
    print(f"compiled batched basin {args.grid}x{args.grid}, {args.cycles} cycles: "
          f"{t_fast:.2f} s ({1e3 * t_fast / n:.3f} ms per trajectory), safe fraction "
          f"{res.safe_fraction:.4f}, mean cycles integrated {res.cycles_done.mean():.1f}")

    # per-trajectory solve_ivp on a random sample of the same grid points
    r = dy.forcing_model(rom, args.vac)
    om = dy.forcing_frequency(r, args.sigma)
    t_end = args.cycles * 2 * math.pi / om
    rng = np.random.default_rng(0)
    idx = rng.choice(n, args.sample, replace=False)
    events = r.contact_events()
    timings = {}
    agree = 0
    for name, fun in (("rom.rhs", r.rhs), ("lean NumPy rhs", lean_rhs(r))):
        t0 = time.perf_counter()
        for flat in idx:
            j, i = divmod(int(flat), args.grid)
            x0 = dy.state_from_body_center(r, (res.wc[i], res.wcdot[j], *res.sense_initial))
            sol = solve_ivp(fun, (0.0, t_end), x0, args=(om,), method="DOP853", rtol=rtol,
                            atol=atol, events=events)
            pulled = any(len(te) for te in sol.t_events)
            if name == "rom.rhs":
                agree += int(pulled == (res.labels[j, i] == -1))
        timings[name] = (time.perf_counter() - t0) / args.sample
    print(f"label agreement (pull-in vs bounded) on the sample: {agree}/{args.sample}")
    for name, per in timings.items():
        full = per * n
        print(f"solve_ivp DOP853 per trajectory ({name}): {1e3 * per:.1f} ms -> extrapolated "
              f"{full:.0f} s = {full / 3600:.2f} h for the grid; speed-up {full / t_fast:.0f}x")

    if args.resume_check:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "basin.npz"
            half = args.grid // 2

            def stop(done: int, total: int) -> None:
                if done == half:
                    raise KeyboardInterrupt

            t0 = time.perf_counter()
            part = dy.basin(rom, args.vac, args.sigma, grid=args.grid, cycles=args.cycles,
                            attractors=atts, rtol=rtol, atol=atol, checkpoint=path,
                            progress=stop)
            t1 = time.perf_counter()
            rest: list[int] = []
            full_r = dy.basin(rom, args.vac, args.sigma, grid=args.grid, cycles=args.cycles,
                              attractors=atts, rtol=rtol, atol=atol, checkpoint=path,
                              progress=lambda d, t: rest.append(d))
            t2 = time.perf_counter()
            print(f"interrupted after {part.rows_done} rows ({t1 - t0:.1f} s): "
                  f"'{part.message}'; resumed {len(rest)} rows ({t2 - t1:.1f} s): "
                  f"'{full_r.message}'; identical to the uninterrupted run: "
                  f"{bool(np.array_equal(full_r.labels, res.labels))}")


if __name__ == "__main__":
    main()
