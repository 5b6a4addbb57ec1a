"""Start-up benchmark of the command-line interface (fresh processes, warm disk caches).

Run: ``python benchmarks/bench_startup.py [--repeats N] [--skip-shooting]``. Each case is run
``N`` times (default 7) as a fresh subprocess, interleaved with the others so that a load
change on a shared machine hits every case alike; the median and the minimum wall time are
printed, with their ratio to the baseline ``python -c "import scipy.optimize,
scipy.integrate"`` measured in the same run. The package is taken from this checkout's
``src`` (put first on ``PYTHONPATH``); the ``beamgyro`` console script next to the
interpreter is used (not a pyenv shim), else the same entry point through ``python -c``.

``--compare OTHER_SRC`` times the same cases with another checkout's ``src`` too (e.g. the
commit before a change), interleaved in the same run, so both see the same machine load.

The shooting case is issue 10's cold target: the fresh-process
``frequency-response --method shooting --vac 1.2 --sigma-min -600 --sigma-max 300`` within a
third of AUTO-07p's 5.7 s for the same branch (start-up included), i.e. at most
:data:`SHOOTING_TARGET_S`; its line at the end gives the median and the best time, the target
(judged on the median) and the ratio to the baseline. ``--only-shooting`` times just that
case and the baseline.

One untimed warm-up run per case fills the disk caches (generated ROM and slow-flow code,
numba kernels, byte code) so the numbers are those of an installed tool's every call.
Speed is measured here, never asserted in the tests.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: issue 10: a third of AUTO-07p's 5.7 s (the same branch, start-up included, this machine)
SHOOTING_TARGET_S = 5.7 / 3
SHOOTING_LABEL = ("frequency-response --method shooting --vac 1.2 "
                  "--sigma-min -600 --sigma-max 300 --json")

BASELINE = ("baseline: import scipy.optimize, scipy.integrate",
            [sys.executable, "-c", "import scipy.optimize, scipy.integrate"])


def _beamgyro() -> list[str]:
    script = Path(sys.executable).with_name("beamgyro")
    if script.is_file():
        return [sys.executable, str(script)]
    return [sys.executable, "-c", "import sys; from beamgyro.cli import app; sys.exit(app())"]


def cases(skip_shooting: bool = False, only_shooting: bool = False
          ) -> list[tuple[str, list[str]]]:
    bg = _beamgyro()
    shooting = (SHOOTING_LABEL,
                [*bg, "frequency-response", "--method", "shooting", "--vac", "1.2",
                 "--sigma-min", "-600", "--sigma-max", "300", "--json"])
    if only_shooting:
        return [shooting]
    out = [
        ("beamgyro --help", [*bg, "--help"]),
        ("beamgyro modes --json", [*bg, "modes", "--json"]),
        ("frequency-response --method perturbation --vac 1.2 --json",
         [*bg, "frequency-response", "--method", "perturbation", "--vac", "1.2", "--json"]),
    ]
    if not skip_shooting:
        out.append(shooting)
    return out


def _env(src: Path = SRC) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(src), env.get("PYTHONPATH")) if p)
    return env


def _run(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    # exit 1 is a result too: the perturbation response at 1.2 V passes contact (its message
    # says so, docs/robustness.md); anything else is a failure of the benchmark
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n"
                           + proc.stderr.decode(errors="replace")[-2000:])
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--skip-shooting", action="store_true")
    ap.add_argument("--only-shooting", action="store_true",
                    help="time only the shooting command (and the baseline)")
    ap.add_argument("--compare", type=Path, default=None, metavar="OTHER_SRC",
                    help="another checkout's src directory, timed in the same run")
    args = ap.parse_args()
    env = _env()
    todo = [(BASELINE[0], BASELINE[1], env)]
    todo += [(label, cmd, env) for label, cmd in cases(args.skip_shooting, args.only_shooting)]
    if args.compare is not None:
        other = _env(args.compare.resolve())
        todo += [(f"[other] {label}", cmd, other) for label, cmd in cases(args.skip_shooting,
                                                                  args.only_shooting)]
    for _, cmd, e in todo:  # warm-up: byte code and disk caches
        _run(cmd, e)
    times: dict[str, list[float]] = {label: [] for label, _, _ in todo}
    for _ in range(args.repeats):
        for label, cmd, e in todo:
            times[label].append(_run(cmd, e))
    base_med = statistics.median(times[BASELINE[0]])
    base_min = min(times[BASELINE[0]])
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, {args.repeats} repeats, "
          f"package from {SRC}"
          + (f"; [other] = {args.compare.resolve()}" if args.compare is not None else ""))
    print(f"{'case':<96} {'median s':>9} {'min s':>7} {'x base':>7} {'(min)':>6}")
    for label, _, _ in todo:
        med, lo = statistics.median(times[label]), min(times[label])
        print(f"{label:<96} {med:9.3f} {lo:7.3f} {med / base_med:7.2f} {lo / base_min:6.2f}")
    for prefix in ("", "[other] "):
        label = prefix + SHOOTING_LABEL
        if label in times:
            lo, med = min(times[label]), statistics.median(times[label])
            verdict = "met" if med <= SHOOTING_TARGET_S else "not met"
            print(f"{prefix}issue-10 target: shooting command median {med:.3f} s (best "
                  f"{lo:.3f} s) vs target {SHOOTING_TARGET_S:.2f} s ({verdict}, judged on the "
                  f"median); {lo / base_min:.2f} x the baseline's best {base_min:.3f} s")


if __name__ == "__main__":
    main()
