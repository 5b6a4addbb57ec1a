"""First-run benchmark: a fresh install's first ``beamgyro report`` and shooting branch.

Run: ``python benchmarks/bench_firstrun.py [--repeats N] [--source TREE] [--compare OTHER]
[--full]``.

What a new user meets (issue 23, item 8): a fresh virtual environment with the package
installed from ``TREE`` (default: this checkout) by ``pip install``, an empty numba cache
(``NUMBA_CACHE_DIR``) and an empty beamgyro cache (``BEAMGYRO_CACHE_DIR``). In it are timed,
end to end as fresh processes,

* the README's first command, ``beamgyro report`` (the design report of the thesis device),
  cold (empty caches) and then warm (the caches the cold run left);
* ``beamgyro frequency-response --method shooting --vac 1.2 ...`` (the first shooting
  branch), cold and warm.

Each cold run gets its own empty cache folders; the cases are interleaved and repeated
``N`` times (default 2) and the table gives the minimum with every run and the 1-minute load
average (``os.getloadavg``) read just before it (the machine is shared: a high load explains
a slow run), and the CPU seconds of the command and its helpers (less sensitive to the load).
The table also says whether the command wrote the one-line compile notice to stderr
(expected cold, not warm). ``--compare OTHER`` installs a second tree (e.g. the commit
before a change: ``git archive HEAD~3 | tar -x -C /tmp/before``) into its own environment
and interleaves its runs with the first one's, so that both see the same load.

By default the virtual environment is created with ``--system-site-packages`` and the package
installed with ``--no-deps`` (the dependencies are those of the interpreter running this
script; no download). ``--full`` installs into an isolated environment with every dependency
from the index (pip's wheel cache is reused between runs). Either way the package files are
new, so numba's cache sees a fresh install. The matplotlib font cache (``MPLCONFIGDIR``) is
the user's (not ours to fill). Speed is measured here, never asserted in the tests.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

REPORT = ("report", ["report"])
SHOOTING = ("frequency-response --method shooting --vac 1.2 --sigma-min -600 --sigma-max 300",
            ["frequency-response", "--method", "shooting", "--vac", "1.2", "--sigma-min",
             "-600", "--sigma-max", "300", "--json"])
#: issue 23 item 8
TARGETS = {("report", "cold"): 60.0, ("report", "warm"): 25.0,
           (SHOOTING[0], "cold"): 5.0}
NOTICE = "beamgyro: compiling"


def make_venv(where: Path, source: Path, full: bool) -> Path:
    """A fresh virtual environment in ``where`` with the package from ``source``."""
    args = [sys.executable, "-m", "venv", str(where)]
    if not full:
        args.insert(3, "--system-site-packages")
    subprocess.run(args, check=True)
    py = where / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    if not full:
        pip.append("--no-deps")
    t0 = time.perf_counter()
    subprocess.run([*pip, str(source)], check=True)
    print(f"installed {source} into {where} ({time.perf_counter() - t0:.1f} s, "
          f"{'isolated, with dependencies' if full else '--system-site-packages --no-deps'})",
          flush=True)
    # the installed package, not an editable install of the interpreter's site-packages
    out = subprocess.run([str(py), "-c", "import beamgyro; print(beamgyro.__file__)"],
                         check=True, capture_output=True, text=True, cwd=where).stdout.strip()
    if not out.startswith(str(where)):
        raise RuntimeError(f"the venv imports beamgyro from {out}, not from {where}")
    return where / "bin" / "beamgyro"


def run(script: Path, args: list[str], caches: Path, cwd: Path, timeout: float
        ) -> tuple[float, float, bool, float]:
    """(seconds, load average before, compile notice on stderr, CPU seconds) of one run.

    The CPU seconds (user + system of the process and the helpers it waited for) depend
    less on the machine's load than the wall time."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "BEAMGYRO_NO_CACHE", "NUMBA_DISABLE_JIT")}
    env["NUMBA_CACHE_DIR"] = str(caches / "numba")
    env["BEAMGYRO_CACHE_DIR"] = str(caches / "beamgyro")
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([str(script), *args], env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, timeout=timeout)
    dt = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    err = proc.stderr.decode(errors="replace")
    # exit 1 is a result too (the shooting branch's upper part passes contact)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"beamgyro {' '.join(args)} failed ({proc.returncode}):\n"
                           + err[-3000:])
    return dt, load, NOTICE in err, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--source", type=Path, default=ROOT,
                    help="the source tree to install (default: this checkout)")
    ap.add_argument("--compare", type=Path, default=None, metavar="OTHER",
                    help="a second source tree, installed and timed interleaved")
    ap.add_argument("--full", action="store_true",
                    help="isolated venv, dependencies installed from the index")
    ap.add_argument("--skip-report", action="store_true", help="only the shooting command")
    ap.add_argument("--timeout", type=float, default=1200.0)
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_firstrun_"))
    try:
        trees = [("", args.source.resolve())]
        if args.compare is not None:
            trees.append(("[other] ", args.compare.resolve()))
        scripts = {tag: make_venv(tmp / f"venv{i}", src, args.full)
                   for i, (tag, src) in enumerate(trees)}
        cases = [SHOOTING] if args.skip_report else [REPORT, SHOOTING]
        rows: dict[tuple[str, str], list[tuple[float, float, bool, float]]] = {}
        for rep in range(args.repeats):
            for label, cmd in cases:
                for i, (tag, _) in enumerate(trees):
                    caches = tmp / f"caches_{i}_{label.split()[0]}_{rep}"
                    work = tmp / f"work_{i}_{rep}"
                    work.mkdir(exist_ok=True)
                    for state in ("cold", "warm"):
                        r = run(scripts[tag], cmd, caches, work, args.timeout)
                        rows.setdefault((tag + label, state), []).append(r)
                        print(f"  run {rep + 1}: {tag}{label} {state}: {r[0]:.2f} s, CPU "
                              f"{r[3]:.2f} s (load {r[1]:.2f}, notice "
                              f"{'yes' if r[2] else 'no'})", flush=True)
                    shutil.rmtree(caches, ignore_errors=True)
        print(f"\npython {sys.version.split()[0]}, {os.cpu_count()} CPUs, {args.repeats} "
              f"repeats, source {trees[0][1]}"
              + (f"; [other] = {trees[1][1]}" if len(trees) > 1 else ""))
        print(f"{'command':<48} {'state':<5} {'min s':>7} {'target':>6} {'min CPU':>8}  "
              "runs: s (load avg; CPU s) [n: notice on stderr]")
        for (label, state), rs in rows.items():
            lo = min(r[0] for r in rs)
            target = TARGETS.get((label.replace("[other] ", ""), state))
            tgt = "" if target is None else f"{target:.0f}"
            mark = "" if target is None else (" met" if lo <= target else " NOT met")
            runs = ", ".join(f"{t:.2f} ({ld:.2f}; {c:.1f}){' [n]' if n else ''}"
                             for t, ld, n, c in rs)
            short = label.split(" --sigma")[0].replace(" --method shooting", " shooting")
            print(f"{short:<48} {state:<5} {lo:7.2f} {tgt:>6} "
                  f"{min(r[3] for r in rs):8.1f}  {runs}{mark}")
        print(f"(shooting: beamgyro {SHOOTING[0]})")
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
