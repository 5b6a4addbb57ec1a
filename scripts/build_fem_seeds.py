"""Write the FE comparison of the built-in thesis device's report into the package.

Run after changing a source in the key of :func:`beamgyro.fem.compare.compare_geometries`
(the FE modules, the 1D modes / equilibrium / statics / groups) or the thesis device:

    PYTHONPATH=src python scripts/build_fem_seeds.py

It computes the comparison afresh (no cache), writes
``src/beamgyro/fem/_seeds/fem_compare_<portable key>.json`` and removes the seeds of other
keys. ``tests/test_firstrun.py`` fails while the shipped seed is stale.
"""

from __future__ import annotations

import os
import time

os.environ["BEAMGYRO_NO_CACHE"] = "1"  # compute, never read a cache

from beamgyro.fem.compare import SEED_DIRECTORY, build_seed  # noqa: E402


def main() -> None:
    t0 = time.perf_counter()
    path = build_seed()
    for old in SEED_DIRECTORY.glob("fem_compare_*.json"):
        if old != path:
            old.unlink()
            print(f"removed {old.name}")
    print(f"wrote {path} ({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
