"""Safe file output (beamgyro._core.files) and the CLI's output paths: every bad path is one line
``error: <option> = ...`` before anything is computed or printed; writes are atomic under
unique temporary names; a damaged basin checkpoint is one line, never overwritten."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np
import pytest
from concurrency import run_writers  # tests/concurrency.py
from typer.testing import CliRunner

from beamgyro._core import files as fileio
from beamgyro.cli import app
from beamgyro.device import DeviceError

runner = CliRunner()

UNWRITABLE = Path("/proc")  # not writable even by root (a chmod'ed folder is, for root)
needs_proc = pytest.mark.skipif(not UNWRITABLE.is_dir(), reason="needs Linux /proc")


def _one_line_error(res, option: str) -> str:
    """Exit 2, stdout empty, one line on stderr ``error: <option> = ...``, no traceback."""
    assert res.exit_code == 2, (res.exit_code, res.output)
    assert res.stdout == "", res.stdout
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: {option} = "), lines[0]
    assert "Traceback" not in res.output
    return lines[0]


# -----------------------------------------------------------------------------------------
# check_writable
# -----------------------------------------------------------------------------------------
def test_check_writable_reasons(tmp_path):
    (tmp_path / "adir.png").mkdir()
    (tmp_path / "afile.png").write_bytes(b"x")
    ok = tmp_path / "new.png"
    assert fileio.check_writable("plot", ok, suffixes=(".png",)) == ok
    assert fileio.check_writable("plot", tmp_path / "afile.png") == tmp_path / "afile.png"
    assert fileio.check_writable("out", tmp_path / "a" / "b", kind="dir") == tmp_path / "a/b"
    cases = [
        (tmp_path / "missing" / "x.png", "file", r"folder '.*missing' does not exist"),
        (tmp_path / "adir.png", "file", "is a directory"),
        (tmp_path / "afile.png", "dir", "is a file, not a folder"),
        (tmp_path / "afile.png" / "sub", "dir", "is a file, not a folder"),
        (tmp_path / "afile.png" / "x.png", "file", "is not a folder"),
        (tmp_path / "x.txt", "file", r"must end in \.png"),
        (tmp_path / ("n" * 300 + ".png"), "file", "name too long"),
        (tmp_path / ("n" * 300), "dir", "name too long"),
    ]
    if UNWRITABLE.is_dir():
        cases += [(UNWRITABLE / "x.png", "file", "folder '/proc' is not writable"),
                  (UNWRITABLE / "new", "dir", "folder '/proc' is not writable")]
    for path, kind, reason in cases:
        with pytest.raises(DeviceError, match=reason) as info:
            fileio.check_writable("plot", path, kind=kind, suffixes=(".png",))
        assert str(info.value).startswith(f"plot = {path}: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.png", "afile.png"]  # no probe


def test_output_errors_is_one_line(tmp_path):
    with pytest.raises(DeviceError, match=r"^plot = x.png: No space left on device$"):
        with fileio.output_errors("plot", "x.png"):
            raise OSError(28, "No space left on device")


# -----------------------------------------------------------------------------------------
# atomic_write / atomic_path
# -----------------------------------------------------------------------------------------
def test_atomic_write_replaces_and_keeps_permissions(tmp_path):
    path = tmp_path / "a.txt"
    fileio.atomic_write(path, "old")
    assert path.read_text() == "old"
    path.chmod(0o640)
    fileio.atomic_write(path, b"new")
    assert path.read_bytes() == b"new"
    assert path.stat().st_mode & 0o777 == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_atomic_path_names_are_unique_and_hidden(tmp_path):
    path = tmp_path / "c.npz"
    names = []
    with fileio.atomic_path(path) as t1, fileio.atomic_path(path) as t2:
        names = [t1.name, t2.name]
        assert t1 != t2 and t1.parent == t2.parent == tmp_path
        assert all(n.startswith(".c.npz.") and n.endswith(".npz") for n in names)
        t1.write_bytes(b"1")
        t2.write_bytes(b"2")
    assert path.read_bytes() == b"1"  # t1 was renamed last (outer context exits last)
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]


def test_failure_mid_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("original")
    with pytest.raises(RuntimeError), fileio.atomic_path(path) as tmp:
        tmp.write_text("half of the new cont")
        raise RuntimeError("disk full")
    assert path.read_text() == "original"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_very_long_name_gets_a_shorter_temporary(tmp_path):
    path = tmp_path / ("n" * 230 + ".txt")
    fileio.atomic_write(path, "x")
    assert path.read_text() == "x"


def _write_many(path: str, tag: int, n: int) -> None:
    for i in range(n):
        with fileio.atomic_path(path, suffix=".npz") as tmp:
            np.savez(tmp, tag=np.array(tag), i=np.array(i), data=np.full(2000, tag))


def test_concurrent_writers_always_leave_a_complete_file(tmp_path):
    path = tmp_path / "shared.npz"
    _write_many(str(path), 0, 1)
    stop = threading.Event()
    bad: list = []

    def reader() -> None:
        while not stop.is_set():
            with np.load(path) as f:  # must always be a complete archive
                if not np.all(f["data"] == int(f["tag"])):
                    bad.append(int(f["tag"]))

    th = threading.Thread(target=reader)
    th.start()
    try:
        run_writers(_write_many, [(str(path), k, 30) for k in (1, 2, 3)],
                    [(str(path), k, 30) for k in (4, 5)])
    finally:
        stop.set()
    th.join()
    assert not bad
    with np.load(path) as f:
        assert int(f["tag"]) in (1, 2, 3, 4, 5) and int(f["i"]) == 29
    assert [p.name for p in tmp_path.iterdir()] == ["shared.npz"]


# -----------------------------------------------------------------------------------------
# the CLI: every path that is written is checked before computing
# -----------------------------------------------------------------------------------------
@needs_proc
def test_plot_in_unwritable_folder(tmp_path):
    line = _one_line_error(runner.invoke(app, ["frequencies", "--json", "--plot",
                                               "/proc/x.png"]), "plot")
    assert "not writable" in line


def test_plot_in_missing_folder_and_wrong_suffix(tmp_path):
    line = _one_line_error(runner.invoke(app, ["frequencies", "--json", "--plot",
                                               str(tmp_path / "no" / "x.png")]), "plot")
    assert "does not exist" in line
    line = _one_line_error(runner.invoke(app, ["separatrix", "--plot",
                                               str(tmp_path / "x.txt")]), "plot")
    assert "must end in .png" in line
    assert list(tmp_path.iterdir()) == []


def test_save_to_a_directory(tmp_path):
    (tmp_path / "d.nc").mkdir()
    line = _one_line_error(runner.invoke(app, ["modes", "--json", "--save",
                                               str(tmp_path / "d.nc")]), "save")
    assert "is a directory" in line


def test_report_out_is_an_existing_file(tmp_path):
    f = tmp_path / "afile"
    f.write_text("mine")
    line = _one_line_error(runner.invoke(app, ["report", "--out", str(f)]), "out")
    assert "is a file, not a folder" in line and f.read_text() == "mine"


@needs_proc
def test_reproduce_out_unwritable():
    _one_line_error(runner.invoke(app, ["reproduce", "--json", "--out", "/proc/x.md"]), "out")


def test_device_init_paths(tmp_path):
    line = _one_line_error(runner.invoke(app, ["device", "init",
                                               str(tmp_path / "missing" / "x.toml")]), "path")
    assert "does not exist" in line
    (tmp_path / "d.toml").mkdir()
    assert "is a directory" in _one_line_error(
        runner.invoke(app, ["device", "init", str(tmp_path / "d.toml")]), "path")
    assert "must end in .toml" in _one_line_error(
        runner.invoke(app, ["device", "init", str(tmp_path / "x.txt")]), "path")
    mine = tmp_path / "mine.toml"
    mine.write_text("not overwritten")
    assert "file exists" in _one_line_error(runner.invoke(app, ["device", "init", str(mine)]),
                                            "path")
    assert mine.read_text() == "not overwritten"


def test_device_init_json(tmp_path):
    path = tmp_path / "my_gyro.toml"
    res = runner.invoke(app, ["device", "init", str(path), "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout) == {"path": str(path), "name": "my_gyro", "written": True}
    res = runner.invoke(app, ["device", "init", str(path), "--json", "--force"])
    assert res.exit_code == 0 and json.loads(res.stdout)["written"] is True
    from beamgyro import Device

    assert Device.from_toml(path).name == "my_gyro"
    assert [p.name for p in tmp_path.iterdir()] == ["my_gyro.toml"]


@needs_proc
def test_basin_checkpoint_unwritable():
    line = _one_line_error(runner.invoke(app, [
        "basin", "--grid", "4", "--cycles", "2", "--json", "--checkpoint", "/proc/x.npz"]),
        "checkpoint")
    assert "not writable" in line


def test_write_failure_while_plotting_is_one_line(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    def full(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full)
    path = tmp_path / "s.png"
    res = runner.invoke(app, ["separatrix", "--json", "--plot", str(path)])
    line = _one_line_error(res, "plot")
    assert line == f"error: plot = {path}: No space left on device"
    assert list(tmp_path.iterdir()) == []


# -----------------------------------------------------------------------------------------
# basin checkpoints
# -----------------------------------------------------------------------------------------
BASIN = ["basin", "--grid", "4", "--cycles", "2", "--json"]


@pytest.fixture(scope="module")
def good_checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ck") / "good.npz"
    res = runner.invoke(app, [*BASIN, "--checkpoint", str(path)])
    assert res.exit_code == 0, res.output
    assert [p.name for p in path.parent.iterdir()] == ["good.npz"]  # no temporary left
    return path, json.loads(res.stdout)


@pytest.mark.parametrize("damage", ["truncated", "zero-byte", "garbage", "foreign", "npy"])
def test_damaged_checkpoint_is_one_line_and_kept(tmp_path, good_checkpoint, damage):
    good, _ = good_checkpoint
    path = tmp_path / "ck.npz"
    data = good.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "zero-byte":
        path.write_bytes(b"")
    elif damage == "garbage":
        path.write_text("some notes of mine")
    elif damage == "foreign":
        np.savez(path, labels=np.zeros((4, 4)))
    else:
        with open(path, "wb") as f:
            np.save(f, np.arange(3))
    before = path.read_bytes()
    line = _one_line_error(runner.invoke(app, [*BASIN, "--checkpoint", str(path)]),
                           "checkpoint")
    assert f"checkpoint = {str(path)!r}: damaged or not a beamgyro checkpoint (" in line
    assert line.endswith("); delete it or choose another path")
    assert path.read_bytes() == before  # never overwritten


def test_checkpoint_for_other_settings_still_refused(tmp_path, good_checkpoint):
    good, _ = good_checkpoint
    path = tmp_path / "ck.npz"
    path.write_bytes(good.read_bytes())
    line = _one_line_error(runner.invoke(app, ["basin", "--grid", "4", "--cycles", "3",
                                               "--json", "--checkpoint", str(path)]),
                           "checkpoint")
    assert "other settings" in line


def test_checkpoint_resumes_with_the_same_result(tmp_path, good_checkpoint):
    good, first = good_checkpoint
    path = tmp_path / "ck.npz"
    path.write_bytes(good.read_bytes())
    res = runner.invoke(app, [*BASIN, "--checkpoint", str(path)])
    assert res.exit_code == 0, res.output
    again = json.loads(res.stdout)
    assert again["labels"] == first["labels"] and again["message"].startswith("ok (resumed")
    assert [p.name for p in tmp_path.iterdir()] == ["ck.npz"]


# -----------------------------------------------------------------------------------------
# report --json
# -----------------------------------------------------------------------------------------
def test_report_json_summary(tmp_path, monkeypatch):
    from beamgyro import report as rep
    from beamgyro.report.base import Section, Table

    def fine(device):
        return Section("fine section", ["text", Table(["a"], [["1"]])])

    def broken(device):
        raise RuntimeError("boom")

    real = rep.build_report
    monkeypatch.setattr(rep, "build_report",
                        lambda dev, out, builders=None, **kw: real(dev, out, [fine, broken], **kw))
    out = tmp_path / "r"
    res = runner.invoke(app, ["report", "--json", "--out", str(out)])
    assert res.exit_code == 1, res.output  # a section failed: not a full report
    data = json.loads(res.stdout)
    assert set(data) == {"markdown", "html", "figures", "sections", "failed_sections",
                         "seconds", "success", "message", "values"}
    assert data["markdown"] == str(out / "report.md") and Path(data["html"]).is_file()
    assert data["sections"] == [
        {"title": "fine section", "ok": True, "message": "ok"},
        {"title": "broken", "ok": False, "message": "RuntimeError: boom"}]
    assert data["failed_sections"] == ["broken"] and data["success"] is False
    assert "broken" in data["message"]
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "report.md"]


def test_every_command_takes_json_and_device_where_one_applies():
    import typer

    group = typer.main.get_group(app)
    # the thesis device; the start of a device file; the kernels (no device)
    no_device = {"reproduce", "device init", "warmup"}
    seen = []

    def walk(g, prefix: str = "") -> None:
        for name, cmd in g.commands.items():
            if hasattr(cmd, "commands"):
                walk(cmd, f"{prefix}{name} ")
                continue
            full = prefix + name
            seen.append(full)
            opts = {o for p in cmd.params for o in getattr(p, "opts", [])
                    if not getattr(p, "hidden", False)}  # reproduce's hidden --device explains
            assert "--json" in opts, full
            assert ("--device" in opts) == (full not in no_device), full

    walk(group)
    assert {"report", "reproduce", "device init", "basin"} <= set(seen)
    res = runner.invoke(app, ["reproduce", "--help"], terminal_width=200)
    assert "thesis device" in res.stdout


@pytest.mark.parametrize("kind", ["file", "dir"])
@pytest.mark.parametrize("empty", ["", "   ", b""])
def test_an_empty_path_is_refused_not_taken_for_the_current_folder(kind, empty, tmp_path,
                                                                  monkeypatch):
    from beamgyro._core.files import check_writable, writable_problem

    monkeypatch.chdir(tmp_path)
    assert writable_problem(empty, kind) == "must not be empty"
    with pytest.raises(DeviceError, match=r"^store = .*: must not be empty$"):
        check_writable("store", empty, kind)
    assert list(tmp_path.iterdir()) == []
