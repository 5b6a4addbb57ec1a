"""Benchmark: harmonic-balance frequency-response branch vs the shooting branch, and the
convergence of harmonic balance in H against shooting.

Run: ``python benchmarks/bench_harmonic.py [--repeat 3] [--hmax 8]``.

Both methods continue the thesis device's frequency-response (V_w = 10.731 V, V_v = 3 V,
Ω = 18 °/s, Q = 400) over σ ∈ [−300, 200] Hz with the same continuation engine and settings,
each point with its Floquet multipliers: shooting (:func:`beamgyro.shooting.frequency_response`,
compiled variational DOP853, the baseline) and harmonic balance
(:func:`beamgyro.harmonic.frequency_response`, H harmonics, AFT, Hill multipliers). The best of
``--repeat`` runs of each, in the same process; ratio = HB time / shooting time.

Convergence table: for H = 1..hmax, the largest |Δ max w_c| and |Δ min w_c| between the HB orbit
(Newton at the same σ, started from the shooting orbit's Fourier coefficients) and the shooting
orbit, over orbits every ~25 Hz of every shooting branch (stable and unstable; V_AC = 0.3 and
1.2 V), and the fold σ difference.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from beamgyro.device import Device
from beamgyro.harmonic import frequency_response as hb_fr
from beamgyro.harmonic import harmonic_orbit
from beamgyro.harmonic.core import Basis
from beamgyro.harmonic.rom import Extremes, RomSystem, harmonic_options
from beamgyro.rom.build import rom_at
from beamgyro.shooting import frequency_response as sh_fr
from beamgyro.shooting import periodic_orbits

WINDOW = (-300.0, 200.0)


def best(fn, repeat: int):
    out, t = None, math.inf
    for _ in range(repeat):
        out = fn()
        t = min(t, out.seconds)
    return out, t


def reference_orbits(rom, vac: float, sh) -> list:
    """Shooting orbits every ~25 Hz on every branch of the shooting response."""
    orbits = []
    for sigma in np.arange(WINDOW[0] + 10.0, WINDOW[1], 25.0):
        orbits += periodic_orbits(rom, float(sigma), vac, response=sh).orbits
    return orbits


def coefficients_of(rom, orbit, h: int) -> np.ndarray:
    """Fourier coefficients (2H+1, 2) of the shooting orbit's modal coordinates (single-mode)."""
    w, v = orbit.samples[:-1, 0], orbit.samples[:-1, 2]
    q = np.column_stack([w / rom.gamma[0], v / rom.chi[0]])
    spec = np.fft.rfft(q, axis=0) / q.shape[0]
    out = np.zeros((2 * h + 1, 2))
    out[0] = spec[0].real
    for k in range(1, h + 1):
        out[2 * k - 1] = 2 * spec[k].real
        out[2 * k] = -2 * spec[k].imag
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--hmax", type=int, default=8)
    args = ap.parse_args()
    rom = rom_at(Device.thesis())
    sh_fr(rom, 0.3, WINDOW)  # compile / warm caches
    hb_fr(rom, 0.3, WINDOW)
    print("frequency-response branch, sigma in [-300, 200] Hz (best of "
          f"{args.repeat}; ratio = HB / shooting)")
    print(f"{'V_AC':>5} {'method':>18} {'points':>6} {'time [s]':>9} {'ratio':>6} "
          f"{'folds [Hz]':>24}")
    shooting = {}
    for vac in (0.3, 1.2):
        sh, ts = best(lambda v=vac: sh_fr(rom, v, WINDOW), args.repeat)
        shooting[vac] = sh
        folds = ", ".join(f"{f.parameter:.3f}" for f in sh.folds) or "-"
        print(f"{vac:5.1f} {'shooting':>18} {sh.n_points:6d} {ts:9.3f} {1.0:6.2f} {folds:>24}")
        for h in (2, 4, 6, 8):
            hb, th = best(lambda v=vac, hh=h: hb_fr(rom, v, WINDOW, harmonics=hh), args.repeat)
            folds = ", ".join(f"{f.parameter:.3f}" for f in hb.folds) or "-"
            print(f"{vac:5.1f} {f'HB H={h}':>18} {hb.n_points:6d} {th:9.3f} {th / ts:6.2f} "
                  f"{folds:>24}")
        hb, th = best(lambda v=vac: hb_fr(rom, v, WINDOW, harmonics=4, stability=False),
                      args.repeat)
        print(f"{vac:5.1f} {'HB H=4 no Hill':>18} {hb.n_points:6d} {th:9.3f} {th / ts:6.2f}")
    print()
    print("convergence in H: max |Δ max w_c|, max |Δ min w_c| [gap] vs shooting orbits; "
          "fold σ difference [Hz]")
    print(f"{'H':>3} {'V_AC=0.3 max':>13} {'min':>9} {'V_AC=1.2 max':>13} {'min':>9} "
          f"{'Δ fold σ':>9}")
    refs = {vac: reference_orbits(rom, vac, shooting[vac]) for vac in (0.3, 1.2)}
    sh_fold = shooting[1.2].folds[0].parameter
    for h in range(1, args.hmax + 1):
        row = []
        for vac in (0.3, 1.2):
            sysm = RomSystem(rom, "sigma_hz", vac, harmonic_options(harmonics=h))
            ext = Extremes(sysm, Basis(h))
            emax = emin = 0.0
            for o in refs[vac]:
                c, _, ok, _ = harmonic_orbit(sysm.system, coefficients_of(rom, o, h),
                                             o.sigma_hz, harmonics=h)
                if not ok:
                    emax = emin = math.nan
                    break
                dmax, dmin, _, _ = ext(c)
                emax = max(emax, abs(dmax - o.drive_max))
                emin = max(emin, abs(dmin - o.drive_min))
            row += [emax, emin]
        hb = hb_fr(rom, 1.2, WINDOW, harmonics=h)
        dfold = abs(hb.folds[0].parameter - sh_fold) if hb.folds else math.nan
        print(f"{h:3d} {row[0]:13.2e} {row[1]:9.2e} {row[2]:13.2e} {row[3]:9.2e} {dfold:9.2e}")
    print(f"({len(refs[0.3])} and {len(refs[1.2])} reference orbits)")


if __name__ == "__main__":
    main()
