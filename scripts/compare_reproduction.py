"""Compare ``beamgyro reproduce --json`` with a table saved before a change.

Usage::

    beamgyro reproduce --json > now.json
    python scripts/compare_reproduction.py docs/reproduction_before_issue10.json now.json

Every row before must still be there (matched by place and quantity, same relative order),
with the same unit and thesis value; "ours" must agree to a relative 1e-9 (numbers) or exactly
(text). New rows are listed, not counted as differences. Exit status 1 on any difference.
"""

from __future__ import annotations

import json
import sys


def compare(before: list[dict], after: list[dict], rel: float = 1e-9) -> list[str]:
    """Differences between two reproduction tables, as readable lines.

    Rows are matched by (place, quantity): every row of ``before`` must be in ``after``, in the
    same relative order, with the same unit and thesis value and "ours" equal to ``rel``. Rows
    that only ``after`` has are new capabilities' rows: listed by :func:`added`, not differences.
    """
    out = []
    index = {(b["where"], b["quantity"]): i for i, b in enumerate(after)}
    last = -1
    for a in before:
        i = index.get((a["where"], a["quantity"]))
        if i is None:
            out.append(f"{a['quantity'][:60]}: row missing")
            continue
        if i < last:
            out.append(f"{a['quantity'][:60]}: row moved before an earlier row")
        last = max(last, i)
        b = after[i]
        for key in ("unit", "thesis"):
            if a[key] != b[key]:
                out.append(f"{a['quantity'][:60]}: {key} {a[key]!r} -> {b[key]!r}")
        x, y = a["ours"], b["ours"]
        numbers = all(isinstance(v, int | float) for v in (x, y))
        if numbers and not (x == y or abs(x - y) <= rel * max(abs(x), abs(y))):
            out.append(f"{a['quantity'][:60]}: ours {x!r} -> {y!r}")
        elif not numbers and x != y:
            out.append(f"{a['quantity'][:60]}: ours {x!r} -> {y!r}")
    return out


def added(before: list[dict], after: list[dict]) -> list[dict]:
    """Rows of ``after`` that ``before`` does not have (matched by place and quantity)."""
    known = {(a["where"], a["quantity"]) for a in before}
    return [b for b in after if (b["where"], b["quantity"]) not in known]


def main() -> int:
    before, after = (json.load(open(p))["rows"] for p in sys.argv[1:3])
    diffs = compare(before, after)
    for line in diffs:
        print(line)
    for row in added(before, after):
        print(f"new row: {row['where']} | {row['quantity'][:60]} | ours {row['ours']!r}")
    print(f"{len(before)} rows before, {len(after)} after, {len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
