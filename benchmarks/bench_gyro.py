"""Benchmark of the gyroscope in operation (:func:`beamgyro.gyro.simulate_gyro`).

Run: ``python benchmarks/bench_gyro.py [--full-seconds S] [--envelope-seconds S]
[--baseline-seconds S] [--datasheet]``. Prints simulated seconds per wall-clock second of

* the carrier-resolved closed loop (compiled: numerics.closed_loop + gyro.kernels) for the
  AM, rebalance and FM readouts,
* the envelope model for the same readouts,
* a plain ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) of the same closed loop: the ROM
  with the exact electrostatic force (``ReducedOrderModel.electrostatic_force``) integrated one
  drive-NCO cycle at a time, the same discrete-time electronics (their plain-Python form)
  between cycles, demodulation from the dense output,

all in the same process (targets of issue 11: ≥ 50× for the carrier-resolved path, ≥ 1000
simulated s per wall s for the envelope path), and with ``--datasheet`` the wall time of
``beamgyro datasheet`` (target: under 3 minutes).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time

import numpy as np

from beamgyro.device import Device
from beamgyro.gyro import electronics as kn
from beamgyro.gyro.loops import design_loops
from beamgyro.gyro.plant import gyro_plant
from beamgyro.gyro.readout import electronics_setup
from beamgyro.gyro.simulate import GyroOptions, simulate_gyro
from beamgyro.rom.build import rom_at


def solve_ivp_closed_loop(rom, seconds: float, rate_deg_s: float = 10.0,
                          amplitude: float = 0.1, samples: int = 24) -> tuple[float, float]:
    """(simulated s, wall s) of the AM closed loop with solve_ivp per drive cycle."""
    from scipy.integrate import solve_ivp

    plant = gyro_plant(rom)
    r0 = plant.rom
    opts = GyroOptions(readout="am", drive_amplitude=amplitude)
    design = design_loops(plant, opts.loops, amplitude)
    cfg, st = electronics_setup(plant, design, opts.loops, "am", amplitude)
    minv = np.linalg.inv(r0.mass)
    damping, k0, g = r0.damping, r0.rate_stiffness((0.0, 0.0, 0.0)), r0.gyroscopic
    k2 = plant.rate_stiffness2
    om = rate_deg_s * plant.deg
    n = r0.n_dof
    y = np.concatenate([plant.s0, np.zeros(n)])
    electronics = kn.electronics.py_func
    t_hat, t_end = 0.0, seconds / plant.kappa
    t0 = time.perf_counter()
    while t_hat < t_end:
        w, vac = st[kn.S_OSC_D], st[kn.S_OSC_D + 2]
        period = 2 * math.pi / w

        def f(t, x, w=w, vac=vac):
            s, u = x[:n], x[n:]
            fe = r0.electrostatic_force(s, r0.drive_dc + vac * math.cos(w * t), r0.sense_dc)
            acc = minv @ (fe - (damping + om * g) @ u - (k0 + om * om * k2) @ s)
            return np.concatenate([u, acc])

        sol = solve_ivp(f, (0.0, period), y, method="DOP853", rtol=1e-10, atol=1e-12,
                        dense_output=True)
        tk = period * np.arange(1, samples + 1) / samples
        xs = sol.sol(tk)
        y = sol.y[:, -1]
        wc, vc = r0.center_deflections(xs[:n].T)
        th = w * tk
        zd = complex(2 * np.mean((wc - plant.w0) * np.cos(th)),
                     -2 * np.mean((wc - plant.w0) * np.sin(th)))
        zs = complex(2 * np.mean((vc - plant.v0) * np.cos(th)),
                     -2 * np.mean((vc - plant.v0) * np.sin(th)))
        electronics(period, zd, zs, st, cfg)
        t_hat += period
    return t_hat * plant.kappa, time.perf_counter() - t0


def _speed(rom, **kw) -> tuple[float, dict]:
    run = simulate_gyro(rom, GyroOptions(**kw))
    return run.simulated_s / run.wall_s, run.figures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full-seconds", type=float, default=0.3)
    ap.add_argument("--envelope-seconds", type=float, default=200.0)
    ap.add_argument("--baseline-seconds", type=float, default=0.005)
    ap.add_argument("--datasheet", action="store_true")
    args = ap.parse_args()
    rom = rom_at(Device.thesis())
    # warm-up (numba load / compile outside the timings)
    for fid in ("full", "envelope"):
        for ro in ("am", "rebalance", "fm"):
            simulate_gyro(rom, GyroOptions(readout=ro, fidelity=fid, duration_s=0.01))
    sim_b, wall_b = solve_ivp_closed_loop(rom, args.baseline_seconds)
    base = sim_b / wall_b
    print(f"baseline solve_ivp closed loop (AM, full ROM): {base:.4g} sim-s/wall-s "
          f"({sim_b:.3g} s in {wall_b:.3g} s)")
    print(f"{'fidelity':<10}{'readout':<11}{'sim-s/wall-s':>14}{'vs solve_ivp':>14}"
          f"{'rate est.':>12}")
    for fid, secs in (("full", args.full_seconds), ("envelope", args.envelope_seconds)):
        for ro in ("am", "rebalance", "fm"):
            rate = "300" if ro == "fm" else "10"
            sp, figs = _speed(rom, readout=ro, fidelity=fid, duration_s=secs, rate=rate,
                              record_rate_hz=200.0, drive_amplitude=0.1)
            print(f"{fid:<10}{ro:<11}{sp:>14.4g}{sp / base:>13.4g}x"
                  f"{figs['rate_estimate_deg_s']:>12.5g}")
    if args.datasheet:
        t0 = time.perf_counter()
        rc = subprocess.run([sys.executable, "-m", "beamgyro", "datasheet", "--json"],
                            capture_output=True, text=True).returncode
        print(f"beamgyro datasheet --json: {time.perf_counter() - t0:.1f} s wall (exit {rc}; "
              "target < 180 s)")


if __name__ == "__main__":
    main()
