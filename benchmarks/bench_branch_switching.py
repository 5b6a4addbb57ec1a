"""Benchmark: branch switching at the period-doubling of the thesis device (issue 13).

Times the shooting force-response at σ = −245 Hz up to 10.5 V without switching (the plain
baseline: the period-1 branch through both cyclic folds to the period-doubling and contact)
and with ``switch=True`` (plus the switch at the PD and the period-2T branch up to contact),
in the same process, after a warm-up run (numba compilation excluded). Also the generic
path: the logistic map's period-2 branch against its own period-1 branch.

    PYTHONPATH=src python benchmarks/bench_branch_switching.py
"""

from __future__ import annotations

import time

import numpy as np


def _best(fn, repeat: int = 2) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    from beamgyro.device import Device
    from beamgyro.rom.build import rom_at
    from beamgyro.shooting import force_response
    from beamgyro.shooting.branch_switching import (
        SwitchOptions,
        continue_period_map,
        switch_period_doubling,
    )

    rom = rom_at(Device.thesis())
    force_response(rom, -245.0, 10.5, switch=True)  # warm-up (compilation, caches)
    t_plain, plain = _best(lambda: force_response(rom, -245.0, 10.5))
    t_sw, sw = _best(lambda: force_response(rom, -245.0, 10.5, switch=True))
    n2 = sum(b.parameter.size for b in sw.branches if b.period_multiple == 2)
    pd = [p.parameter for p in sw.special_points if p.kind == "period-doubling"]
    print(f"thesis force-response σ = -245 Hz, 0..10.5 V: plain {t_plain:.2f} s "
          f"({plain.n_points} points); with switching {t_sw:.2f} s (+{n2} period-2T points); "
          f"switching + 2T branch = {t_sw - t_plain:.2f} s = {(t_sw - t_plain) / t_plain:.2f} x "
          f"the plain sweep; PDs at {', '.join(f'{p:.5f}' for p in pd)} V")

    def logistic(x, p):
        x0 = float(x[0])
        return (np.array([p * x0 * (1 - x0)]), np.array([[p * (1 - 2 * x0)]]),
                np.array([x0 * (1 - x0)]))

    opt = SwitchOptions(p_min=2.5, p_max=3.5, ds=0.05, ds_max=0.1, tol=1e-12)
    t1, br = _best(lambda: continue_period_map(logistic, np.array([0.6]), 2.5, opt), 5)
    pdp = next(s for s in br.special_points if s["kind"] == "period-doubling")
    t2, b2 = _best(lambda: switch_period_doubling(logistic, pdp, opt), 5)
    print(f"logistic map: period-1 branch {1e3 * t1:.1f} ms ({br.n_points} points), switch + "
          f"period-2 branch {1e3 * t2:.1f} ms ({b2.n_points} points), ratio {t2 / t1:.2f}")


if __name__ == "__main__":
    main()
