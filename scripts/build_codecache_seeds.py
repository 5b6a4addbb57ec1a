"""Rebuild the generated-code entries shipped with the package (beamgyro/_core/_codecache_seeds).

Usage::

    python scripts/build_codecache_seeds.py

Derives (or loads from the user cache) every derivation the package uses -- the ROM
coefficients with 1 to 5 modes per axis and both slow-flow forms -- and writes each entry to
:data:`beamgyro._core.codecache.SEED_DIRECTORY` under its portable key (no sympy version), removing
stale entries of the same derivations. Run it after changing ``rom/derive.py``,
``rom/kinematics.py``, ``perturbation/derivation.py`` or ``perturbation/mms.py``; the test
``tests/test_codecache.py::test_shipped_entries_are_current`` says when it is needed. A cold
5-mode derivation takes a few minutes.
"""

from __future__ import annotations

import json
import sys
import time

from beamgyro._core import codecache
from beamgyro.perturbation import derivation
from beamgyro.rom import coefficients

MODES = range(1, 6)
FORMS = ("taylor", "multiplied")


def entries() -> list[tuple[str, codecache.DerivationKey]]:
    """(name, key) of every shipped derivation."""
    out = [(coefficients._cache_name(n, n), coefficients._cache_key(n, n)) for n in MODES]
    out += [(f"slow_flow_{form}", derivation._cache_key(form)) for form in FORMS]
    return out


def build() -> None:
    """Make sure every entry is in the user cache (deriving it when cold)."""
    for n in MODES:
        t0 = time.perf_counter()
        coefficients.numeric_evaluator(n, n)
        print(f"rom {n}x{n}: {time.perf_counter() - t0:.1f} s", flush=True)
    for form in FORMS:
        derivation._compiled(form)


def main() -> int:
    if not codecache.enabled():
        print("BEAMGYRO_NO_CACHE is set: nothing to ship", file=sys.stderr)
        return 1
    build()
    codecache.SEED_DIRECTORY.mkdir(exist_ok=True)
    for name, key in entries():
        path = codecache.entry_path(name, key)
        if not path.exists():  # answered by a shipped entry that is still current
            path = codecache.seed_path(name, key.portable)
        doc = json.loads(path.read_text())
        doc["key"] = key.portable
        doc["checksum"] = codecache._checksum(doc)
        target = codecache.seed_path(name, key.portable)
        for old in codecache.SEED_DIRECTORY.glob(f"{name}_*.json"):
            if old != target:
                old.unlink()
        target.write_text(json.dumps(doc, sort_keys=True))
        print(f"wrote {target.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
