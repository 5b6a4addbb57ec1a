"""Long fuzzing run of the CLI contract (docs/robustness.md), in subprocesses with a time bound.

Draws random hostile command lines for every command (``tests/cli_fuzz.py``, the same
generator the test suite runs ~60 of) and randomly corrupted device files (bytes flipped,
inserted or deleted; values, units, keys and structure replaced), runs each as a real
``beamgyro`` process and counts how each ended: ok / no-result (exit 1 with success false) /
clean error (exit 2, one line) -- and the breaches: tracebacks, internal errors, printed
warnings, other exit statuses, hangs (over ``--timeout``). Prints progress, the counts, and
each breach's command line and last stderr line.

    python benchmarks/fuzz_cli.py --cases 400 --devices 200 --seed 1 [--jobs 2] [--json]

Exit status 1 when any breach was found.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import cli_fuzz  # noqa: E402  (tests/cli_fuzz.py)

from beamgyro.device import Device  # noqa: E402

ENTRY = "from beamgyro.cli import app; app()"

VALUES = ['"1e300 m"', '"-1 um"', '"nan um"', '"inf GPa"', '""', '"10"', "10", "-3", "1e309",
          '"1 ' + "m" * 40 + '!"', '"10 um um um"', '"10 furlongs"', "true", "[1, 2]",
          "{a = 1}", '"' + "9" * 400 + ' um"', '"0 um"', '"1e-300 m"', '"10 um"', '"3 V"',
          '"1e9 deg/s"', '"400"', '"٣ um"', '"10 kHz"']


def corrupt(text: str, rng: random.Random) -> bytes:
    """A randomly damaged copy of a valid device file."""
    lines = text.splitlines()
    kind = rng.choice(["bytes", "value", "value", "key", "structure", "unit"])
    if kind == "bytes":
        data = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(data))
            op = rng.choice(["flip", "insert", "delete"])
            if op == "flip":
                data[i] = rng.randrange(256)
            elif op == "insert":
                data.insert(i, rng.randrange(256))
            else:
                del data[i]
        return bytes(data)
    idx = [i for i, ln in enumerate(lines) if "=" in ln and not ln.startswith("name")]
    i = rng.choice(idx)
    key, _, _ = lines[i].partition("=")
    if kind == "value":
        lines[i] = f"{key}= {rng.choice(VALUES)}"
    elif kind == "unit":
        lines[i] = lines[i].replace(" um", rng.choice([" V", " kg", " um^2", "", " µm", " mm"]))
    elif kind == "key":
        op = rng.choice(["delete", "rename", "add"])
        if op == "delete":
            del lines[i]
        elif op == "rename":
            lines[i] = "bogus_" + lines[i]
        else:
            lines.insert(i, f"{key.strip()}_extra = 1")
    else:
        heads = [j for j, ln in enumerate(lines) if ln.startswith("[")]
        j = rng.choice(heads)
        op = rng.choice(["drop", "duplicate", "value", "array"])
        name = lines[j].split("]")[0].strip("[")
        if op == "drop":
            del lines[j]
        elif op == "duplicate":
            lines.append(lines[j])
        elif op == "value":
            lines[j] = f"{name} = 3"
        else:
            lines[j] = f"[[{name}]]"
    return "\n".join(lines).encode()


def run_one(args: list[str], timeout: float) -> tuple[list[str], str, str]:
    """(args, outcome, detail) of one subprocess run."""
    env = dict(os.environ, PYTHONPATH=str(HERE.parent / "src"), OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", ENTRY, *args], capture_output=True,
                              text=True, timeout=timeout, env=env, errors="replace")
    except subprocess.TimeoutExpired:
        return args, "hang", f"over {timeout:.0f} s"
    seconds = time.perf_counter() - t0
    try:
        out = cli_fuzz.check(args, proc.returncode, proc.stdout, proc.stderr, seconds,
                             time_limit=timeout)
    except AssertionError as exc:
        text = str(exc)
        head = text.split(":", 1)[0]  # check() names the breach first
        kind = {"traceback": "traceback", "internal error": "internal",
                "warning printed": "warning"}.get(head, "hang" if head.startswith("over")
                                                    else "breach")
        return args, kind, text[:600]
    return args, out.kind, ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=300, help="random command lines")
    ap.add_argument("--devices", type=int, default=150, help="corrupted device files")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60.0, help="time bound per run [s]")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    opts = ap.parse_args()

    rng = random.Random(opts.seed)
    tmp = Path(tempfile.mkdtemp(prefix="beamgyro-fuzz-"))
    files = cli_fuzz.prepare(tmp)
    table = cli_fuzz.commands()
    cases = [cli_fuzz.draw(rng, files, table) for _ in range(opts.cases)]
    good = Device.thesis().to_toml()
    for k in range(opts.devices):
        path = tmp / f"corrupt_{k}.toml"
        path.write_bytes(corrupt(good, rng))
        cases.append([rng.choice(["modes", "frequencies", "pull-in", "noise"]), "--device",
                      str(path), "--json"])

    counts: Counter[str] = Counter()
    breaches: list[tuple[list[str], str, str]] = []
    t0 = time.perf_counter()
    with ThreadPoolExecutor(opts.jobs) as pool:
        for n, (args, kind, detail) in enumerate(
                pool.map(lambda a: run_one(a, opts.timeout), cases), 1):
            counts[kind] += 1
            if detail:
                breaches.append((args, kind, detail))
            if n % 25 == 0 or n == len(cases):
                print(f"[{n}/{len(cases)}] {dict(counts)} {time.perf_counter() - t0:.0f} s",
                      file=sys.stderr, flush=True)
    summary = {"inputs": len(cases), "command_lines": opts.cases,
               "device_files": opts.devices, "seed": opts.seed, "counts": dict(counts),
               "tracebacks": counts["traceback"], "hangs": counts["hang"],
               "internal_errors": counts["internal"], "other_breaches": counts["breach"]
               + counts["warning"], "seconds": round(time.perf_counter() - t0, 1),
               "breaches": [{"args": a, "kind": k, "detail": d} for a, k, d in breaches]}
    if opts.json:
        print(json.dumps(summary, indent=2))
    else:
        for _args, k, d in breaches:
            print(f"{k}: {d}")
        print({k: v for k, v in summary.items() if k != "breaches"})
    return 1 if breaches else 0


if __name__ == "__main__":
    sys.exit(main())
