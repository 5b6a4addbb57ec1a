"""The CLI contract of docs/robustness.md on any command line: exit 0 with valid output, 1 with
a result that says why it is not valid, 2 with one line ``error: <field> = <value>: <rule>``;
unknown failures are one line ``internal error`` (70), interrupts one line (130); never a
traceback. Ends with a bounded, derandomised fuzz of every command (tests/cli_fuzz.py; the long
run with counts is benchmarks/fuzz_cli.py)."""

from __future__ import annotations

import random
import time
from pathlib import Path

import cli_fuzz  # tests/ is on sys.path (pytest rootdir conftest)
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import beamgyro.structure.modes
from beamgyro.cli import app
from beamgyro.cli.common import EXIT_INTERNAL, EXIT_INTERRUPTED

runner = CliRunner()


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


@pytest.mark.parametrize(("args", "names"), [
    (["modes", "--axis", "foo"], ["--axis", "'foo'", "drive"]),
    (["modes", "--axis=foo"], ["--axis", "'foo'"]),
    (["modes", "--count", "x"], ["--count", "'x'", "integer"]),
    (["static", "--dc", "x"], ["--dc", "'x'", "number"]),
    (["modes", "--rate", "1"], ["--rate", "no such option", "'modes'"]),
    (["static"], ["--dc", "required"]),
    (["static", "--dc"], ["--dc", "requires an argument"]),
    (["modes", "extra"], ["extra"]),
    (["nonsense"], ["nonsense"]),
    (["device", "nope"], ["nope"]),
    (["reproduce", "--device", "x.toml"], ["--device", "thesis device", "report --device"]),
])
def test_usage_errors_are_one_line(args, names):
    """click's boxed multi-line usage block is replaced by one line naming option and value."""
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = _lines(res.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "╭" not in res.stderr and "Usage:" not in res.stderr
    for name in names:
        assert name in lines[0], (name, lines[0])


def test_no_arguments_print_the_help():
    res = runner.invoke(app, [])
    assert "Usage" in res.output and "frequency-response" in res.output


def test_an_unexpected_exception_is_one_line(monkeypatch):
    """A bug is reported as one ``internal error`` line with exit 70, not a traceback; with
    BEAMGYRO_DEBUG=1 the exception propagates for the developer."""

    def boom(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(beamgyro.structure.modes, "natural_frequencies", boom)
    res = runner.invoke(app, ["modes", "--json"])
    assert res.exit_code == EXIT_INTERNAL
    lines = _lines(res.stderr)
    assert len(lines) == 1 and lines[0].startswith("internal error: ZeroDivisionError")
    assert "Traceback" not in res.output and res.stdout == ""
    monkeypatch.setenv("BEAMGYRO_DEBUG", "1")
    res = runner.invoke(app, ["modes", "--json"])
    assert isinstance(res.exception, ZeroDivisionError)


def test_an_interrupt_is_one_line(monkeypatch):
    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(beamgyro.structure.modes, "natural_frequencies", stop)
    res = runner.invoke(app, ["modes"])
    assert res.exit_code == EXIT_INTERRUPTED
    lines = _lines(res.stderr)
    assert len(lines) == 1 and lines[0].startswith("interrupted"), res.stderr


def test_messages_are_cut():
    """A huge value is never echoed in full."""
    res = runner.invoke(app, ["modes", "--axis", "x" * 100_000])
    assert res.exit_code == 2
    assert len(res.stderr) < 500


@pytest.fixture(scope="module")
def fuzz_files(tmp_path_factory):
    """The fuzz's files; the fuzz runs in their folder, so that a relative output path (or
    one a command would take as the current folder) never writes into the checkout."""
    root = tmp_path_factory.mktemp("fuzz")
    files = cli_fuzz.prepare(root)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)
        yield files


def test_every_command_is_fuzzed():
    """The fuzz covers every leaf command of the app (found by introspection)."""
    table = cli_fuzz.commands()
    assert {"modes", "basin", "noise", "report", "reproduce", "device init"} <= set(table)
    rng = random.Random(0)
    files = cli_fuzz.Files(Path("/tmp"), ("d.toml",), ("d.toml",), ("c.npz",))
    seen = {" ".join(cli_fuzz.draw(rng, files, table)[:2]) for _ in range(2000)}
    for command in table:
        assert any(s.startswith(command) for s in seen), command


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture,
                                 HealthCheck.too_slow])
@given(rng=st.randoms(use_true_random=False))
def test_fuzz_command_lines(fuzz_files, rng):
    """Random hostile command lines for every command keep the contract (bounded: 150 runs)."""
    args = cli_fuzz.draw(rng, fuzz_files)
    t0 = time.perf_counter()
    res = runner.invoke(app, args)
    seconds = time.perf_counter() - t0
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"beamgyro {' '.join(args)}: raised {res.exception!r}")
    cli_fuzz.check(args, res.exit_code, res.stdout, res.stderr, seconds, time_limit=60.0)
