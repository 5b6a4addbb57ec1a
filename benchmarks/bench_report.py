"""Benchmark of ``beamgyro report`` on the thesis device: seconds per section and row builder.

Run: ``python benchmarks/bench_report.py [--repeat N]`` (warm disk caches: run the report or
this benchmark once first, so numba's and :mod:`beamgyro._core.codecache`'s files exist). Runs
:func:`beamgyro.report.build_report` as the CLI does and times each section from its progress
callbacks (the last one up to the return: it includes waiting for the figure renderer and
writing the HTML). The plain baseline, run in the same process after
:func:`beamgyro.rom.build.clear` and with the attractor cache emptied (no shared results): the
thesis reproduction rows alone (``beamgyro reproduce``'s computation, row builders timed one by
one). Prints the section table, the total and the ratio report / reproduce; with ``--repeat``
the medians (the first run of a process also pays the imports and the loading of compiled code).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from beamgyro.device import Device
from beamgyro.report import ROW_BUILDERS, SECTION_BUILDERS, build_report
from beamgyro.rom import build as operating


def _name(fn) -> str:
    return f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__name__}"


def _report(device: Device) -> tuple[dict[str, float], float]:
    """(seconds per section, total) of one report run."""
    marks: list[tuple[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = build_report(device, tmp, progress=lambda n: marks.append(
            (n, time.perf_counter())))
        t1 = time.perf_counter()
    assert res.success, res.message
    names = [_name(b) for b in SECTION_BUILDERS]
    ends = [t for _, t in marks[1:]] + [t1]
    out = {n: e - s for n, (_, s), e in zip(names, marks, ends, strict=True)}
    return out, t1 - t0


def _clear() -> None:
    """Forget every shared result (compiled code and disk caches stay warm)."""
    from beamgyro.dynamics import attractors

    operating.clear()
    attractors._ATTRACTOR_CACHE.clear()


def _rows() -> dict[str, float]:
    out = {}
    for build in ROW_BUILDERS:
        t0 = time.perf_counter()
        build()
        out[_name(build)] = time.perf_counter() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1, help="runs of each measurement")
    args = ap.parse_args()
    device = Device.thesis()
    secs: list[dict[str, float]] = []
    totals, rows = [], []
    for _ in range(args.repeat):
        _clear()
        sec, total = _report(device)
        secs.append(sec)
        totals.append(total)
        _clear()
        rows.append(_rows())
    med = {k: statistics.median(s[k] for s in secs) for k in secs[0]}
    print(f"{'section (report order, shared results)':52s} {'seconds':>8s}")
    for k, v in med.items():
        print(f"  {k:50s} {v:8.2f}")
    t_total = statistics.median(totals)
    print(f"{'report total':52s} {t_total:8.2f}")
    rmed = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    print(f"\n{'baseline: reproduction rows alone (reproduce)':52s} {'seconds':>8s}")
    for k, v in rmed.items():
        print(f"  {k:50s} {v:8.2f}")
    t_rows = sum(rmed.values())
    print(f"{'reproduce total':52s} {t_rows:8.2f}")
    print(f"ratio report / reproduce: {t_total / t_rows:.2f}")
    print(f"target: report <= 45 s -> {'met' if t_total <= 45.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
