"""Benchmark: one generic DOP853 step taking the right-hand side as an argument vs the copies.

Run: ``python benchmarks/bench_dop853_step.py [--steps 4000] [--repeats 15]``.

The DOP853 stage loop is written three times in the compiled core, once per right-hand side:
:func:`beamgyro.numerics.integrate.rk_step_phase` (phase form, with the variational
equations), :func:`beamgyro.numerics.integrate.rk_step_time` (time form) and
``beamgyro.numerics.closed_loop._step`` (the closed-loop plant). The question (issue 23,
item 4): does numba specialise an ``@njit`` step that receives the rhs dispatcher as a
first-class argument, ``step(f, t, y, h, K, ynew, ytmp, p, extra)``, as well as the copy
that calls its own rhs by name — warm, at compile time, and through the on-disk cache?

Measured in one process, on the thesis device (one mode per axis): for each of the three
right-hand sides a fresh (uncached) copy of the current step and the generic step with a
thin adapter ``f(t, y, out, row, p, extra)``, each driven by the same njit loop of
``--steps`` fixed steps (K[0] carried over, first-same-as-last). Reported: warm time per
step (min over ``--repeats`` interleaved runs) and the ratio generic / copy; compile time of
the first call of each driver (the step and its rhs compiled with it). The library's cached
step is timed as well (it must equal the fresh copy). Finally, in two fresh subprocesses
sharing one cache directory, a ``cache=True`` driver of the generic step is compiled, then
loaded: whether numba caches a function that passes a dispatcher as an argument, and what
loading it costs.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
from numba import njit

from beamgyro.device import Device
from beamgyro.numerics import integrate
from beamgyro.numerics.closed_loop import loop_rhs, pack_loop
from beamgyro.numerics.equations import phase_derivative, rhs
from beamgyro.numerics.integrate import _solution, _stage_state
from beamgyro.numerics.packed import pack
from beamgyro.numerics.status import OK
from beamgyro.numerics.tableau import N_STAGES, C
from beamgyro.rom.build import rom_at
from beamgyro.shooting import linear_orbit

_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}


# -- the copies (as in the library, uncached) ------------------------------------------------
@njit(fastmath=_FM)
def copy_phase(variational, t, y, h, K, ynew, ytmp, p):
    for s in range(1, N_STAGES):
        _stage_state(s, y, h, K, ytmp)
        flag = phase_derivative(t + C[s] * h, ytmp, K, s, p, variational)
        if flag != OK:
            return flag
    _solution(y, h, K, ynew)
    return phase_derivative(t + h, ynew, K, N_STAGES, p, variational)


@njit(fastmath=_FM)
def copy_time(t, y, h, K, ynew, ytmp, p):
    for s in range(1, N_STAGES):
        _stage_state(s, y, h, K, ytmp)
        flag = rhs(t + C[s] * h, ytmp, K, s, p)
        if flag != OK:
            return flag
    _solution(y, h, K, ynew)
    return rhs(t + h, ynew, K, N_STAGES, p)


@njit(fastmath=_FM)
def copy_loop(t, y, h, K, ynew, ytmp, p, x):
    for s in range(1, N_STAGES):
        _stage_state(s, y, h, K, ytmp)
        flag = loop_rhs(t + C[s] * h, ytmp, K, s, p, x)
        if flag != OK:
            return flag
    _solution(y, h, K, ynew)
    return loop_rhs(t + h, ynew, K, N_STAGES, p, x)


# -- the generic step and its adapters ----------------------------------------------------------
@njit(fastmath=_FM)
def generic_step(f, t, y, h, K, ynew, ytmp, p, extra):
    for s in range(1, N_STAGES):
        _stage_state(s, y, h, K, ytmp)
        flag = f(t + C[s] * h, ytmp, K, s, p, extra)
        if flag != OK:
            return flag
    _solution(y, h, K, ynew)
    return f(t + h, ynew, K, N_STAGES, p, extra)


@njit(fastmath=_FM, inline="always")
def f_phase(t, y, out, row, p, variational):
    return phase_derivative(t, y, out, row, p, variational)


@njit(fastmath=_FM, inline="always")
def f_time(t, y, out, row, p, extra):
    return rhs(t, y, out, row, p)


# loop_rhs(t, y, out, row, p, x) already has the generic signature


# -- one source, specialised per rhs at definition time (a closure over the rhs) -------------
def make_step(f):
    @njit(fastmath=_FM)
    def step(t, y, h, K, ynew, ytmp, p, extra):
        for s in range(1, N_STAGES):
            _stage_state(s, y, h, K, ytmp)
            flag = f(t + C[s] * h, ytmp, K, s, p, extra)
            if flag != OK:
                return flag
        _solution(y, h, K, ynew)
        return f(t + h, ynew, K, N_STAGES, p, extra)

    return step


factory_phase = make_step(f_phase)
factory_time = make_step(f_time)
factory_loop = make_step(loop_rhs)


# -- drivers: n fixed steps, the same loop for every step -------------------------------------
def _driver(step_call: str) -> object:
    src = textwrap.dedent(f"""
        def drive(y0, p, extra, h, n, K, ynew, ytmp):
            y = y0.copy()
            m = y.shape[0]
            t = 0.0
            for k in range(n):
                flag = {step_call}
                if flag != OK:
                    return y, flag
                for i in range(m):
                    y[i] = ynew[i]
                    K[0, i] = K[N_STAGES, i]
                t += h
            return y, OK
    """)
    ns = {"OK": OK, "N_STAGES": N_STAGES, "copy_phase": copy_phase, "copy_time": copy_time,
          "copy_loop": copy_loop, "generic_step": generic_step, "f_phase": f_phase,
          "f_time": f_time, "loop_rhs": loop_rhs, "lib_phase": integrate.rk_step_phase,
          "factory_phase": factory_phase, "factory_time": factory_time,
          "factory_loop": factory_loop,
          "lib_time": integrate.rk_step_time}
    exec(src, ns)  # noqa: S102 - a benchmark builds its drivers from one template
    return njit(fastmath=_FM)(ns["drive"])


CASES = {  # (copy, generic argument, factory closure, library)
    "phase+variational": ("copy_phase(extra, t, y, h, K, ynew, ytmp, p)",
                          "generic_step(f_phase, t, y, h, K, ynew, ytmp, p, extra)",
                          "factory_phase(t, y, h, K, ynew, ytmp, p, extra)",
                          "lib_phase(extra, t, y, h, K, ynew, ytmp, p)"),
    "time": ("copy_time(t, y, h, K, ynew, ytmp, p)",
             "generic_step(f_time, t, y, h, K, ynew, ytmp, p, extra)",
             "factory_time(t, y, h, K, ynew, ytmp, p, extra)",
             "lib_time(t, y, h, K, ynew, ytmp, p)"),
    "closed loop": ("copy_loop(t, y, h, K, ynew, ytmp, p, extra)",
                    "generic_step(loop_rhs, t, y, h, K, ynew, ytmp, p, extra)",
                    "factory_loop(t, y, h, K, ynew, ytmp, p, extra)", None),
}


def _inputs(case: str):
    rom = rom_at(Device.thesis())
    om = rom.groups.nondim_from_hz(rom.effective_frequencies_hz()[0] - 20.0)
    x0 = linear_orbit(rom, -20.0, rom.drive_ac)[0]
    nn = x0.size
    if case == "phase+variational":
        p = pack(rom, om)
        y0 = np.zeros(nn + nn * nn + nn)
        y0[:nn] = x0
        for i in range(nn):
            y0[nn + i * nn + i] = 1.0
        extra, h = True, 2.0 * math.pi / 64
        K = np.empty((N_STAGES + 1, y0.size))
        phase_derivative(0.0, y0, K, 0, p, True)
    elif case == "time":
        p = pack(rom, om)
        y0, extra, h = x0.copy(), np.zeros(1), 2.0 * math.pi / om / 64
        K = np.empty((N_STAGES + 1, y0.size))
        rhs(0.0, y0, K, 0, p)
    else:
        p = pack(rom, om)
        s0 = np.asarray(rom.static_equilibrium_cached, float)
        extra = pack_loop(rom, s0)
        y0, h = x0.copy(), 2.0 * math.pi / om / 64
        K = np.empty((N_STAGES + 1, y0.size))
        loop_rhs(0.0, y0, K, 0, p, extra)
    return y0, p, extra, h, K, np.empty(y0.size), np.empty(y0.size)


def _cache_probe(variant: str) -> tuple[str, float, float, int]:
    """Compile a cache=True driver of the ``variant`` step in one fresh process, load it in
    another (one cache directory): whether numba caches it, and the cost of loading it."""
    if variant == "generic":
        step = """
        @njit(cache=True, fastmath=FM)
        def generic_step(f, t, y, h, K, ynew, ytmp, p, extra):
            for s in range(1, N_STAGES):
                _stage_state(s, y, h, K, ytmp)
                flag = f(t + C[s] * h, ytmp, K, s, p, extra)
                if flag != OK:
                    return flag
            _solution(y, h, K, ynew)
            return f(t + h, ynew, K, N_STAGES, p, extra)

        def the_step(t, y, h, K, ynew, ytmp, p, extra):
            return generic_step(f_time, t, y, h, K, ynew, ytmp, p, extra)
        the_step = njit(cache=True, fastmath=FM, inline="always")(the_step)
        """
    else:
        step = """
        def make_step(f):
            @njit(cache=True, fastmath=FM)
            def step(t, y, h, K, ynew, ytmp, p, extra):
                for s in range(1, N_STAGES):
                    _stage_state(s, y, h, K, ytmp)
                    flag = f(t + C[s] * h, ytmp, K, s, p, extra)
                    if flag != OK:
                        return flag
                _solution(y, h, K, ynew)
                return f(t + h, ynew, K, N_STAGES, p, extra)
            return step

        the_step = make_step(f_time)
        """
    code = textwrap.dedent("""
        import sys, time
        import numpy as np
        from numba import njit
        from beamgyro.numerics.equations import rhs
        from beamgyro.numerics.integrate import _solution, _stage_state
        from beamgyro.numerics.status import OK
        from beamgyro.numerics.tableau import N_STAGES, C
        FM = {"nsz", "arcp", "contract", "afn", "reassoc"}

        @njit(cache=True, fastmath=FM, inline="always")
        def f_time(t, y, out, row, p, extra):
            return rhs(t, y, out, row, p)
        """) + textwrap.dedent(step) + textwrap.dedent("""
        @njit(cache=True, fastmath=FM)
        def drive(y, p, h, n, K, ynew, ytmp):
            for k in range(n):
                the_step(0.0, y, h, K, ynew, ytmp, p, 0.0)
            return ynew[0]

        from beamgyro.device import Device
        from beamgyro.numerics.packed import pack
        from beamgyro.rom.build import rom_at
        p = pack(rom_at(Device.thesis()), 1.0)
        y = np.zeros(4)
        K = np.zeros((N_STAGES + 1, 4))
        t1 = time.perf_counter()
        drive(y, p, 1e-3, 2, K, np.empty(4), np.empty(4))
        t2 = time.perf_counter()
        print(f"{t2 - t1:.4f} {len(drive.stats.cache_hits)}")
    """)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, f"probe_{variant}.py")
        with open(path, "w") as fh:
            fh.write(code)
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "cache"))
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [os.path.join(
            os.path.dirname(os.path.abspath(__file__)), "..", "src"),
            env.get("PYTHONPATH", "")]))
        outs = []
        for _ in range(2):
            r = subprocess.run([sys.executable, path], capture_output=True, text=True,
                               env=env, cwd=tmp, timeout=600)
            if r.returncode != 0:
                return (f"probe failed: {r.stderr.strip().splitlines()[-1]}", math.nan,
                        math.nan, 0)
            outs.append(r.stdout.split())
        warn = " ".join(ln.strip() for ln in r.stderr.splitlines() if "NumbaWarning" in ln)
        warn = warn.replace("\x1b[1m", "").replace("\x1b[0m", "")[:200]
    first, second = float(outs[0][0]), float(outs[1][0])
    hits = int(outs[1][1])
    return (f"cache hit in the second process: {'yes' if hits else 'no'}"
            + (f" ({warn})" if warn else "")), first, second, hits


VARIANTS = ("copy", "generic", "factory", "library")
STEPS = {"phase+variational": (copy_phase, generic_step, factory_phase),
         "time": (copy_time, generic_step, factory_time),
         "closed loop": (copy_loop, generic_step, factory_loop)}


def _machine_code(dispatcher, index: int = -1) -> tuple[int, int]:
    """(instructions, calls) of the compiled step (its largest function), noise-free."""
    asm = list(dispatcher.inspect_asm().values())[index]
    funcs: list[list[str]] = []
    for line in asm.splitlines():
        code = line.split("#")[0].strip()
        if not code or code.startswith("."):
            continue
        if code.endswith(":"):
            funcs.append([])
        elif funcs:
            funcs[-1].append(code.split()[0])
    core = max(funcs, key=len)
    return len(core), sum(op.startswith("call") for op in core)


def _compile_one(case: str, variant: str) -> float:
    """First call minus second call of one fresh driver (the compile time of that step)."""
    call = CASES[case][VARIANTS.index(variant)]
    drv = _driver(call)
    y0, p, extra, h, K, ynew, ytmp = _inputs(case)
    t0 = time.perf_counter()
    drv(y0, p, extra, h, 1, K.copy(), ynew, ytmp)
    t1 = time.perf_counter()
    drv(y0, p, extra, h, 1, K.copy(), ynew, ytmp)
    return (t1 - t0) - (time.perf_counter() - t1)


def _compile_in_fresh_process(case: str, variant: str) -> float:
    r = subprocess.run([sys.executable, __file__, "--compile-one", case, variant],
                       capture_output=True, text=True, timeout=900)
    return float(r.stdout.split()[-1]) if r.returncode == 0 else math.nan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES),
                    help="right-hand sides to time (default: all)")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile timings")
    ap.add_argument("--no-cache-probe", action="store_true")
    ap.add_argument("--compile-one", nargs=2, metavar=("CASE", "VARIANT"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.compile_one:
        print(f"{_compile_one(*args.compile_one):.4f}")
        return
    print(f"DOP853 step, thesis device (1 mode per axis), {args.steps} fixed steps per run, "
          f"min of {args.repeats} interleaved runs; warm µs per step, ratio to the copy")
    print("  copy: the stage loop written for its rhs (as in the library, uncached); generic: "
          "one step taking the rhs as an argument; factory: one source, a closure over the "
          "rhs; library: the cached library step")
    for case in args.cases:
        calls = CASES[case]
        inputs = _inputs(case)
        drivers = {v: _driver(c) for v, c in zip(VARIANTS, calls, strict=True) if c}
        for drv in drivers.values():  # compile
            y0, p, extra, h, K, ynew, ytmp = inputs
            drv(y0, p, extra, h, 1, K.copy(), ynew, ytmp)
        best = {name: math.inf for name in drivers}
        results = {}
        for _ in range(args.repeats):
            for name, drv in drivers.items():
                y0, p, extra, h, K, ynew, ytmp = inputs
                k = K.copy()
                t0 = time.perf_counter()
                y, flag = drv(y0, p, extra, h, args.steps, k, ynew, ytmp)
                best[name] = min(best[name], time.perf_counter() - t0)
                results[name] = (y, flag)
        ref = results["copy"][0]
        parts = []
        for name in drivers:
            assert results[name][1] == OK, (case, name, results[name][1])
            us = 1e6 * best[name] / args.steps
            diff = float(np.max(np.abs(results[name][0] - ref)) / np.max(np.abs(ref)))
            parts.append(f"{name} {us:.3f} ({best[name] / best['copy']:.3f}"
                         + (f", diff {diff:.0e}" if diff else "") + ")")
        print(f"{case:<18} m={inputs[0].size:<3} " + "  ".join(parts))
        sizes = [_machine_code(f, i) for f, i in zip(STEPS[case], (0, -1, 0), strict=True)]
        print(f"{'':<25}machine code of the step (instructions, calls): " + "  ".join(
            f"{v} {n}, {c}" for v, (n, c) in zip(VARIANTS, sizes, strict=False)))
    if not args.no_compile:
        print("compile time of one driver in a fresh process [s] (the step, its rhs inlined):")
        for case in args.cases:
            calls = CASES[case]
            times = {v: _compile_in_fresh_process(case, v)
                     for v, c in zip(VARIANTS, calls, strict=True) if c and v != "library"}
            print(f"  {case:<18} " + "  ".join(f"{v} {t:.2f}" for v, t in times.items()))
    if not args.no_cache_probe:
        for variant in ("generic", "factory"):
            note, first, second, hits = _cache_probe(variant)
            print(f"cache=True {variant} driver: first process {first:.2f} s (compile + run), "
                  f"second {second:.3f} s; {note}")


if __name__ == "__main__":
    main()
