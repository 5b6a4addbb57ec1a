"""The one ending of every command (``cli.finish.finish``), the one progress bar
(``cli.finish.progress``) and the one path check (``cli.common.path_callback``).

The order of ``finish``: save, plot, print (JSON alone on stdout with ``--json``), then the
interrupt (exit 130 after the partial result was printed), then ``success`` false (exit 1, the
JSON still printed, one line on stderr). Every path option refuses an empty path.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
import typer
from cli_fuzz import commands  # tests/cli_fuzz.py: the command table of the app
from rich.console import Console
from typer.testing import CliRunner

import beamgyro
from beamgyro.cli import app, common
from beamgyro.cli.finish import NO_RESULT_PREFIX, finish, progress

runner = CliRunner()
CLI_DIR = Path(beamgyro.__file__).parent / "cli"


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


class _Result:
    """A stand-in analysis result (the shape every command's result has)."""

    def __init__(self, success: bool = True, message: str = "ok") -> None:
        self.success, self.message = success, message

    def to_dict(self) -> dict:
        return {"value": 1.5, "success": self.success, "message": self.message}


# -----------------------------------------------------------------------------------------
# finish: the order
# -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("as_json", [True, False])
def test_finish_saves_then_plots_then_prints(monkeypatch, tmp_path, as_json):
    calls: list[str] = []
    monkeypatch.setattr(common, "save_dataset", lambda obj, path, quiet: calls.append(
        f"save {path.name} quiet={quiet}"))
    monkeypatch.setattr(common, "save_figure", lambda fig, path, quiet: calls.append(
        f"plot {fig} {path.name} quiet={quiet}"))
    monkeypatch.setattr(common, "emit_json", lambda data: calls.append(f"json {data}"))
    monkeypatch.setattr(common, "print_table", lambda title, rows: calls.append(f"table {title}"))
    finish(_Result(), as_json=as_json, save=tmp_path / "r.nc", plot=tmp_path / "r.png",
           figure=lambda: "FIG", table="result")
    last = ("json {'value': 1.5, 'success': True, 'message': 'ok'}" if as_json
            else "table result")
    assert calls == [f"save r.nc quiet={as_json}", f"plot FIG r.png quiet={as_json}", last]


def test_finish_builds_the_figure_and_dataset_only_when_asked(monkeypatch):
    def boom():
        raise AssertionError("built without --plot / --save")

    finish(_Result(), as_json=True, figure=boom, dataset=boom, table=boom)


def test_a_save_failure_is_one_line_before_anything_is_written_or_printed(tmp_path,
                                                                        monkeypatch):
    from beamgyro._core import serialize

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(serialize, "write_netcdf", full)
    nc, png = tmp_path / "s.nc", tmp_path / "s.png"
    for extra in ([], ["--json"]):
        res = runner.invoke(app, ["separatrix", "--save", str(nc), "--plot", str(png), *extra])
        assert res.exit_code == 2, res.output
        assert res.stdout == ""  # no "wrote", no table, no JSON
        assert _lines(res.stderr) == [f"error: save = {nc}: No space left on device"]
        assert list(tmp_path.iterdir()) == []  # the plot comes after the save: not written


def test_the_wrote_lines_come_first_in_the_save_plot_order(tmp_path):
    nc, png = tmp_path / "s.nc", tmp_path / "s.png"
    res = runner.invoke(app, ["separatrix", "--save", str(nc), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert lines[:2] == [f"wrote {nc}", f"wrote {png}"]
    assert "separatrix" in lines[2] and nc.is_file() and png.is_file()
    res = runner.invoke(app, ["separatrix", "--save", str(nc), "--plot", str(png), "--json"])
    assert res.exit_code == 0 and res.stderr == ""
    assert json.loads(res.stdout)["success"] is True  # JSON and nothing else on stdout


# -----------------------------------------------------------------------------------------
# finish: interrupted, success false
# -----------------------------------------------------------------------------------------
def test_an_interrupted_run_prints_and_saves_its_partial_result_then_exits_130(tmp_path,
                                                                            monkeypatch):
    """A SIGINT in the basin (KeyboardInterrupt at a row boundary, as ``check()`` raises it)
    keeps the finished rows: JSON printed, --save written, then ``interrupted:`` and 130."""
    import beamgyro.dynamics as dyn

    real = dyn.basin

    def interrupted_basin(*args, **kwargs):
        def stop(done: int, total: int) -> None:
            if done >= 2:
                raise KeyboardInterrupt

        return real(*args, **{**kwargs, "progress": stop})

    monkeypatch.setattr(dyn, "basin", interrupted_basin)
    nc = tmp_path / "b.nc"
    res = runner.invoke(app, ["basin", "--grid", "4", "--cycles", "3", "--json", "--save",
                              str(nc)])
    assert res.exit_code == common.EXIT_INTERRUPTED, res.output
    data = json.loads(res.stdout)
    assert data["success"] is False and data["message"].startswith("interrupted after 2 of 4")
    assert data["rows_done"] == 2
    labels = np.array(data["labels"])
    assert (labels[:2] != -3).all() and (labels[2:] == -3).all()  # -3: not computed
    assert _lines(res.stderr) == ["interrupted: 2/4 rows computed (not kept: --checkpoint "
                                  "FILE keeps finished rows for a resumed run)"]
    assert nc.is_file()


def test_the_interrupt_wins_over_success_false():
    with pytest.raises(KeyboardInterrupt, match="rows kept"):
        finish(_Result(False, "interrupted after 3 of 10 rows"), as_json=True,
               note="rows kept")
    with pytest.raises(KeyboardInterrupt, match="3 of 10 rows"):  # no note: the message's
        finish({"success": False, "message": "interrupted: 3 of 10 rows"}, as_json=True)


def test_success_false_exits_1_with_the_json_printed_and_one_line():
    """Beyond static pull-in there is no equilibrium (V_PI of the thesis device ~ 40.8 V;
    lumped parallel-plate bound sqrt(8 k g³ / (27 ε A)) is of that order, far below 100 V)."""
    res = runner.invoke(app, ["static", "--dc", "100", "--json"])
    assert res.exit_code == common.EXIT_NO_RESULT, res.output
    data = json.loads(res.stdout)
    assert data["success"] is False and "pull-in" in data["message"]
    assert _lines(res.stderr) == [f"{NO_RESULT_PREFIX}: {data['message']}"]
    text = runner.invoke(app, ["static", "--dc", "100"])
    assert text.exit_code == 1 and "static equilibrium" in text.stdout
    assert _lines(text.stderr) == [f"{NO_RESULT_PREFIX}: {data['message']}"]


def test_finish_on_a_mapping_and_without_a_message(capsys):
    with pytest.raises(typer.Exit) as info:
        finish({"success": False}, as_json=True)
    assert info.value.exit_code == 1
    out, err = capsys.readouterr()
    assert json.loads(out) == {"success": False}
    assert _lines(err) == [f"{NO_RESULT_PREFIX}: success is false"]
    finish({"rows": []}, as_json=True)  # no success key: a valid result, exit 0
    assert json.loads(capsys.readouterr().out) == {"rows": []}


# -----------------------------------------------------------------------------------------
# progress
# -----------------------------------------------------------------------------------------
@pytest.fixture
def terminal(monkeypatch):
    """stderr as a terminal: a rich console writing to a buffer."""
    buf = io.StringIO()
    monkeypatch.setattr(common, "err_console", Console(file=buf, force_terminal=True,
                                                       width=100))
    return buf


def test_progress_draws_nothing_when_quiet_or_not_a_terminal(terminal, monkeypatch):
    with progress("basin", 4, unit="rows", quiet=True) as cb:
        assert cb is None
    assert terminal.getvalue() == ""
    buf = io.StringIO()
    monkeypatch.setattr(common, "err_console", Console(file=buf, force_terminal=False))
    with progress("basin", 4, unit="rows", quiet=False) as cb:
        assert cb is None  # a pipe / file: today's behaviour, no bar
    assert buf.getvalue() == ""


def _plain(text: str) -> str:
    return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)


def test_progress_takes_the_analyses_signatures(terminal):
    with progress("basin", 4, unit="rows", quiet=False) as cb:
        cb(1, 4)
        cb(3, 4)
    assert "basin" in _plain(terminal.getvalue()) and "3/4 rows" in _plain(terminal.getvalue())
    terminal.seek(0), terminal.truncate()
    with progress("sweep", unit="designs", quiet=False) as cb:  # total known only later
        cb(0, 12)
        cb(5, 12)
    assert "5/12 designs" in _plain(terminal.getvalue())
    terminal.seek(0), terminal.truncate()
    with progress("frequency-response", quiet=False) as cb:  # continuation: step, p, state
        cb(7, -12.5, np.zeros(4))
    assert "frequency-response: point 7, parameter -12.5" in _plain(terminal.getvalue())
    terminal.seek(0), terminal.truncate()
    with progress("fem modes", quiet=False) as cb:  # stages as text (markup left alone)
        cb("eigenproblem [123 DOF]")
    assert "fem modes: eigenproblem [123 DOF]" in _plain(terminal.getvalue())
    terminal.seek(0), terminal.truncate()
    with progress("gyro (full)", 0.05, unit="s", quiet=False) as cb:
        cb(0.0123456, 0.05)
    assert "0.0123/0.05 s" in _plain(terminal.getvalue())


def test_a_command_draws_its_bar_on_stderr_and_none_with_json(terminal):
    res = runner.invoke(app, ["basin", "--grid", "4", "--cycles", "3", "--json"])
    assert res.exit_code == 0, res.output
    json.loads(res.stdout)
    assert terminal.getvalue() == "" and res.stderr == ""
    res = runner.invoke(app, ["basin", "--grid", "4", "--cycles", "3"])
    assert res.exit_code == 0, res.output
    assert "4/4 rows" in _plain(terminal.getvalue())  # the bar, on the (terminal) stderr
    assert "rows" not in res.stdout.split("basin of attraction")[0]  # nothing before the table


def test_no_command_module_writes_its_own_ending_or_bar():
    """The ending and the bar live in cli/finish.py only (one of each, issue 23)."""
    own = re.compile(r"Progress\(|\.status\(|typer\.Exit\(|raise_if_interrupted|emit_json\(|"
                     r"save_dataset\(|save_figure\(")
    for path in sorted(CLI_DIR.glob("*.py")):
        if path.name in ("common.py", "finish.py"):
            continue
        hits = [ln for ln in path.read_text().splitlines() if own.search(ln)]
        assert hits == [], (path.name, hits)


# -----------------------------------------------------------------------------------------
# path options: an empty path is refused
# -----------------------------------------------------------------------------------------
def _path_params() -> list[tuple[str, str, bool]]:
    """(command, option or argument name, is_argument) of every path parameter of the app."""
    from cli_fuzz import _annotation

    out = []
    for command, params in commands().items():
        for p in params:
            if _annotation(p) is Path and not getattr(p, "hidden", False):
                argument = p.param_type_name == "argument"
                out.append((command, p.name if argument else p.opts[0], argument))
    return out


PATH_PARAMS = _path_params()


def test_the_table_covers_every_kind_of_path():
    names = {name for _, name, _ in PATH_PARAMS}
    assert {"--save", "--plot", "--out", "--store", "--checkpoint", "--spec", "--device",
            "path"} <= names
    assert len(PATH_PARAMS) > 60


@pytest.mark.parametrize("command, name, argument", PATH_PARAMS,
                         ids=[f"{c} {n}" for c, n, _ in PATH_PARAMS])
def test_an_empty_path_is_refused(command, name, argument, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # "" used to mean the current folder: nothing may land here
    args = [*command.split(), ""] if argument else [*command.split(), name, ""]
    res = runner.invoke(app, args)
    field = name if argument else name.removeprefix("--")
    assert res.exit_code == 2, (args, res.output)
    assert res.stdout == ""
    assert _lines(res.stderr) == [f"error: {field} = '': must not be empty"]
    assert list(tmp_path.iterdir()) == []


def test_a_path_given_as_text_still_works(tmp_path):
    path = tmp_path / "d.toml"
    res = runner.invoke(app, ["device", "init", str(path), "--json"])
    assert res.exit_code == 0 and json.loads(res.stdout)["path"] == str(path)
    res = runner.invoke(app, ["modes", "--device", str(path), "--json", "--count", "1"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["frequencies_hz"][0] > 0
