"""Benchmark of the stochastic simulation (:func:`beamgyro.noise.simulate_noise`).

Run: ``python benchmarks/bench_noise.py [--seconds S]``. Prints simulated seconds of sensor
output per wall-clock second for

* ``simulate_noise(model="linear")``  — exact propagator of the linearised ROM (numba),
* ``simulate_noise(model="nonlinear")`` — full ROM, exponential Strang splitting (numba),
* a plain NumPy Euler-Maruyama loop on ``ReducedOrderModel.rhs`` (the reference baseline),
* a NumPy Euler-Maruyama loop with precomputed matrices (a fairer pure-NumPy baseline),

all measured in the same run, and the ratios. Euler-Maruyama is run at the same 64 steps per
period (it is *not* accurate there: its numerical anti-damping ω²h/2 per unit time exceeds the
physical damping ω/2Q unless h ω ≪ 1/Q, i.e. thousands of steps per period at Q = 400; the
benchmark prints the growth factor per forcing period of the Euler step of the linearised ROM,
|eig(I + hA)|^N, against the physical decay e^{−π/Q}).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from beamgyro.device import Device
from beamgyro.noise import simulate_noise, thermal_energy
from beamgyro.rom.reduced import ReducedOrderModel


def _em_setup(rom: ReducedOrderModel, steps_per_period: int):
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0])
    h = 2 * math.pi / (om * steps_per_period)
    theta = thermal_energy(rom)
    minv = np.linalg.inv(rom.mass)
    amp = minv @ np.diag(np.sqrt(2 * theta * np.diag(rom.damping)))
    return om, h, amp


def em_rom_rhs(rom: ReducedOrderModel, seconds: float, steps_per_period: int = 64,
               seed: int = 0) -> float:
    """Plain Euler-Maruyama on rom.rhs; returns wall s."""
    om, h, amp = _em_setup(rom, steps_per_period)
    n = rom.n_dof
    steps = int(seconds / rom.groups.kappa / h)
    rng = np.random.default_rng(seed)
    x = np.concatenate([rom.static_equilibrium_cached, np.zeros(n)])
    sq = math.sqrt(h)
    t = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        dw = rng.standard_normal(n) * sq
        x = x + rom.rhs(t, x, om) * h
        x[n:] += amp @ dw
        t += h
    return time.perf_counter() - t0


def em_growth_per_period(rom: ReducedOrderModel, steps_per_period: int) -> float:
    """Spectral radius of the Euler step of the linearised ROM, to the N-th power."""
    om, h, _ = _em_setup(rom, steps_per_period)
    n = rom.n_dof
    m, _, k = rom.linear_matrices(rom.rate_hat)
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-minv @ k, -minv @ (rom.damping + rom.rate_hat * rom.gyroscopic)]])
    return float(np.max(np.abs(np.linalg.eigvals(np.eye(2 * n) + h * a)))) ** steps_per_period


def em_matrices(rom: ReducedOrderModel, seconds: float, steps_per_period: int = 64,
                seed: int = 0) -> float:
    """Euler-Maruyama with precomputed matrices (no rom.rhs overhead); returns wall s."""
    om, h, amp = _em_setup(rom, steps_per_period)
    n = rom.n_dof
    minv = np.linalg.inv(rom.mass)
    k_mat = minv @ rom.rate_stiffness()
    c_mat = minv @ (rom.damping + rom.rate_hat * rom.gyroscopic)
    bw, bv = rom.coefficients["beta_drive"], rom.coefficients["beta_sense"]
    g, c = float(rom.gamma[0]), float(rom.chi[0])
    steps = int(seconds / rom.groups.kappa / h)
    rng = np.random.default_rng(seed)
    s = rom.static_equilibrium_cached.copy()
    u = np.zeros(n)
    noise = rng.standard_normal((steps, n)) * math.sqrt(h)
    t0 = time.perf_counter()
    for k in range(steps):
        vw = rom.drive_dc + rom.drive_ac * math.cos(om * k * h)
        fel = np.array([bw * vw * vw * g / (1 - g * s[0]) ** 2,
                        bv * rom.sense_dc**2 * c / (1 - c * s[1]) ** 2])
        a = minv @ fel - k_mat @ s - c_mat @ u
        s = s + u * h
        u = u + a * h + amp @ noise[k]
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated s for the fast paths")
    ap.add_argument("--em-seconds", type=float, default=0.005,
                    help="simulated s for the Euler-Maruyama loops")
    args = ap.parse_args()
    rom = ReducedOrderModel.from_device(Device.thesis())
    # warm-up (numba compilation / cache load)
    simulate_noise(rom, duration_s=0.05, model="linear")
    simulate_noise(rom, duration_s=0.05, model="nonlinear")
    rows = []
    for model in ("linear", "nonlinear"):
        t0 = time.perf_counter()
        sim = simulate_noise(rom, duration_s=args.seconds, model=model, seed=1)
        wall = time.perf_counter() - t0
        rows.append((f"simulate_noise({model}, {sim.steps_per_period} steps/period)",
                     sim.duration_s / wall))
    wall_em = em_rom_rhs(rom, args.em_seconds)
    rows.append(("NumPy Euler-Maruyama on rom.rhs (64 steps/period)", args.em_seconds / wall_em))
    wall_m = em_matrices(rom, args.em_seconds)
    rows.append(("NumPy Euler-Maruyama, precomputed matrices (64 steps/period)",
                 args.em_seconds / wall_m))
    base = rows[2][1]
    print(f"{'path':66s} {'sim s / wall s':>14s} {'vs EM(rom.rhs)':>14s}")
    for name, speed in rows:
        print(f"{name:66s} {speed:14.4g} {speed / base:14.4g}")
    q = rom.device.operation.quality_factor_drive
    for n in (64, 1024, 16384):
        print(f"Euler step growth per period at {n:5d} steps/period: "
              f"{em_growth_per_period(rom, n):.5f} (physical decay e^(-pi/Q) = "
              f"{math.exp(-math.pi / q):.5f})")


if __name__ == "__main__":
    main()
