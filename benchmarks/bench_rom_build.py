"""Benchmark: the walk of a device down to its ROM (``rom_at``), counted and timed.

Run: ``python benchmarks/bench_rom_build.py [--repeat 20]``.

Counts, per call (issue 23 item 3, "the device goes down once"): the nondimensional groups
computed (``structure.groups.nondimensionalize``), calls of ``groups_of``, exact eigenproblems
(``structure.modes.axis_eigenproblem``) and their determinant evaluations, exact static solves
(``structure.equilibrium.static_structure`` calls and the misses of its memo), Device
constructions (pydantic validation) and serialisations (``model_dump_json``), for

* ``rom_at(Device.thesis())`` cold (every process cache emptied: ROMs, rotation limits, static
  solves; the coefficient code cache on disk and the quadrature nodes stay, as in any process
  after its first ROM), warm (the same call again), and
* ``rom_at(dev, OperatingPoint(drive_dc=8))`` (a new point of a cached geometry, then again),
  ``rate_deg_s=100`` likewise, and ``tune_drive_dc(dev, 3.0)`` (DC tuning: one root find over
  exact eigenproblems).

Times are medians over ``--repeat`` calls. The baseline, measured in the same process, is the
plain walk without any cache: ``ReducedOrderModel.from_device(device_at(dev, point))`` after the
caches are emptied (groups, check, two eigenproblems, coefficients).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import Counter
from collections.abc import Callable
from contextlib import contextmanager

from beamgyro.device import Device
from beamgyro.device.operating_point import OperatingPoint, device_at
from beamgyro.rom import build
from beamgyro.rom.reduced import ReducedOrderModel
from beamgyro.statics.tuning import tune_drive_dc
from beamgyro.structure import equilibrium, groups, modes, validity

COUNTS: Counter = Counter()


def _patch_everywhere(module: object, name: str, label: str) -> tuple:
    """Wrap ``module.name`` (and every beamgyro module's binding of it) with a counter."""
    orig = getattr(module, name)

    def counted(*args, **kwargs):
        COUNTS[label] += 1
        return orig(*args, **kwargs)

    bound = [m for m in list(sys.modules.values())
             if m is not None and getattr(m, "__name__", "").startswith("beamgyro")
             and getattr(m, name, None) is orig]
    for m in bound:
        setattr(m, name, counted)
    return orig, bound


@contextmanager
def counting():
    """Count the walk's steps into :data:`COUNTS` while the block runs."""
    patched = [(name, *_patch_everywhere(mod, name, label)) for mod, name, label in (
        (groups, "_groups", "groups computed"),
        (groups, "groups_of", "groups_of calls"),
        (modes, "axis_eigenproblem", "eigenproblems"),
        (modes, "_boundary_det", "det evaluations"),
        (equilibrium, "static_structure", "static_structure calls"),
    )]
    init, dump = Device.__init__, Device.model_dump_json

    def counted_init(self, **data):
        COUNTS["Device()"] += 1
        init(self, **data)

    def counted_dump(self, *args, **kwargs):
        COUNTS["model_dump_json"] += 1
        return dump(self, *args, **kwargs)

    Device.__init__, Device.model_dump_json = counted_init, counted_dump
    try:
        yield
    finally:
        Device.__init__, Device.model_dump_json = init, dump
        for name, orig, bound in patched:
            for m in bound:
                setattr(m, name, orig)


def empty_caches() -> None:
    """Every process cache of the walk: ROMs and bases, rotation limits, static solves."""
    build.clear()
    validity._LIMITS.clear()
    equilibrium._static_structure.cache_clear()


def counted(fn: Callable[[], object]) -> dict[str, int]:
    """The counts of one call of ``fn``."""
    COUNTS.clear()
    misses = equilibrium._static_structure.cache_info().misses
    with counting():
        fn()
    out = dict(COUNTS)
    out["static solves"] = equilibrium._static_structure.cache_info().misses - misses
    return out


def median_time(fn: Callable[[], object], repeat: int, setup: Callable[[], object] = None
                ) -> float:
    times = []
    for _ in range(repeat):
        if setup is not None:
            setup()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


KEYS = ("groups computed", "groups_of calls", "eigenproblems", "det evaluations",
        "static_structure calls", "static solves", "Device()", "model_dump_json")
SHORT = ("groups", "g_of", "eig", "det", "ss", "solve", "Dev()", "dump")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    dev = Device.thesis()
    build.rom_at(Device.thesis_as_printed())  # process warm-up: quadrature nodes, code cache
    dc8, rate100 = OperatingPoint(drive_dc=8.0), OperatingPoint(rate_deg_s=100.0)

    def drop_point_roms() -> None:  # keep the geometry's base ROM, drop the point's ROM
        build._ROMS.clear()
        build.rom_at(dev)

    cases = [
        ("rom_at(thesis) cold", lambda: build.rom_at(dev), empty_caches,
         lambda: ReducedOrderModel.from_device(dev), empty_caches),
        ("rom_at(thesis) warm", lambda: build.rom_at(dev), lambda: build.rom_at(dev),
         None, None),
        ("rom_at(dev, drive_dc=8) new point", lambda: build.rom_at(dev, dc8), drop_point_roms,
         lambda: ReducedOrderModel.from_device(device_at(dev, dc8)), empty_caches),
        ("rom_at(dev, drive_dc=8) again", lambda: build.rom_at(dev, dc8),
         lambda: build.rom_at(dev, dc8), None, None),
        ("rom_at(dev, rate=100) new point", lambda: build.rom_at(dev, rate100),
         drop_point_roms,
         lambda: ReducedOrderModel.from_device(device_at(dev, rate100)), empty_caches),
        ("tune_drive_dc(dev, 3.0) cold", lambda: tune_drive_dc(dev, 3.0), empty_caches,
         None, None),
    ]
    print("counts per call (groups: groups computed, g_of: groups_of calls, eig: exact "
          "eigenproblems,\n det: their determinant evaluations, ss: static_structure calls, "
          "solve: static solves (memo misses),\n Dev(): Device constructions, dump: "
          "model_dump_json)")
    print(f"{'case':36s}" + "".join(f"{s:>7s}" for s in SHORT)
          + f"{'time [ms]':>11s}{'plain [ms]':>11s}{'ratio':>7s}")
    for label, fn, setup, plain, plain_setup in cases:
        setup()
        c = counted(fn)
        t = median_time(fn, args.repeat, setup)
        row = f"{label:36s}" + "".join(f"{c.get(k, 0):7d}" for k in KEYS) + f"{t * 1e3:11.3f}"
        if plain is not None:
            tp = median_time(plain, args.repeat, plain_setup)
            row += f"{tp * 1e3:11.3f}{t / tp:7.3f}"
        print(row)


if __name__ == "__main__":
    main()
