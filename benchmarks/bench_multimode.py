"""Benchmark: cost of the N-mode Galerkin ROM (N = 1..5) against the single-mode baseline.

Run: ``python benchmarks/bench_multimode.py [--n-max 5]``.

For each N, in one process (the ratios are against N = 1 and, for statics, against the exact
method, both timed here): building the ROM (warm coefficient cache; the first build of a
3- to 5-mode ROM runs the sympy derivation once, minutes, then it is on disk), the Galerkin
static pull-in, and a shooting frequency-response branch (V_AC = 0.3 V, σ ∈ [−20, 20] Hz) —
the compiled variational integration grows with (2N)². The convergence table of the report
(:func:`beamgyro.statics.convergence.galerkin_convergence`) is timed at the end.
"""

from __future__ import annotations

import argparse
import time

from beamgyro.device import Device
from beamgyro.rom import build as operating
from beamgyro.shooting import frequency_response
from beamgyro.statics import pull_in
from beamgyro.statics.convergence import galerkin_convergence


def _timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-max", type=int, default=5)
    args = ap.parse_args()
    dev = Device.thesis()
    frequency_response(operating.rom_at(dev), vac=0.3, sigma_hz=(-20.0, 20.0))  # compile
    exact, t_exact = _timed(pull_in, dev, "drive", 0.0, "exact")
    print(f"exact pull-in {exact.voltage_v:.9f} V in {t_exact * 1e3:.1f} ms")
    base = {}
    print(" N  ROM build [s]  ×N=1   pull-in [V]    [ms]  ×exact  shooting [s]  points  ×N=1")
    for n in range(1, args.n_max + 1):
        operating.clear()
        rom, t_rom = _timed(operating.rom_at, dev, n_modes=n)
        pi, t_pi = _timed(pull_in, dev, "drive", 0.0, "galerkin", n_modes=n)
        fr, t_fr = _timed(frequency_response, rom, vac=0.3, sigma_hz=(-20.0, 20.0))
        if n == 1:
            base = {"rom": t_rom, "fr": t_fr / max(fr.n_points, 1)}
        per_point = t_fr / max(fr.n_points, 1)
        print(f"{n:2d}  {t_rom:12.3f}  {t_rom / base['rom']:5.2f}  {pi.voltage_v:.9f}  "
              f"{t_pi * 1e3:6.1f}  {t_pi / t_exact:6.2f}  {t_fr:12.3f}  {fr.n_points:6d}  "
              f"{per_point / base['fr']:5.2f}")
    operating.clear()
    _, t_conv = _timed(galerkin_convergence, dev)
    print(f"convergence table N = 1..{args.n_max}: {t_conv:.2f} s")


if __name__ == "__main__":
    main()
