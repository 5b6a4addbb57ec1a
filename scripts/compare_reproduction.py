"""Compare ``beamgyro reproduce --json`` with a table saved before a change.

Usage::

    beamgyro reproduce --json > now.json
    python scripts/compare_reproduction.py docs/reproduction_before_issue10.json now.json

Rows must match in order, place, quantity, unit and thesis value; "ours" must agree to a
relative 1e-9 (numbers) or exactly (text). Exit status 1 on any difference.
"""

from __future__ import annotations

import json
import sys


def compare(before: list[dict], after: list[dict], rel: float = 1e-9) -> list[str]:
    """Differences between two reproduction tables, as readable lines."""
    out = []
    if len(before) != len(after):
        out.append(f"row count {len(before)} -> {len(after)}")
    for a, b in zip(before, after, strict=False):
        for key in ("where", "quantity", "unit", "thesis"):
            if a[key] != b[key]:
                out.append(f"{a['quantity'][:60]}: {key} {a[key]!r} -> {b[key]!r}")
        x, y = a["ours"], b["ours"]
        numbers = all(isinstance(v, int | float) for v in (x, y))
        if numbers and not (x == y or abs(x - y) <= rel * max(abs(x), abs(y))):
            out.append(f"{a['quantity'][:60]}: ours {x!r} -> {y!r}")
        elif not numbers and x != y:
            out.append(f"{a['quantity'][:60]}: ours {x!r} -> {y!r}")
    return out


def main() -> int:
    before, after = (json.load(open(p))["rows"] for p in sys.argv[1:3])
    diffs = compare(before, after)
    for line in diffs:
        print(line)
    print(f"{len(before)} rows before, {len(after)} after, {len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
