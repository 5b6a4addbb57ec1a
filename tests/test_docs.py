"""The documentation site builds with no warnings (``sphinx-build -W``), and its generated
CLI reference lists every command of the app (issue 16: the site skeleton)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import typer

from beamgyro.cli import app

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.mark.slow
def test_site_builds_without_warnings_and_lists_every_command(tmp_path):
    pytest.importorskip("sphinx", reason="install the [test] extras (sphinx is one)")
    out = tmp_path / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", "-D", "plot_gallery=0",
         "-d", str(tmp_path / "dt"), str(DOCS), str(out)],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    cli = (out / "cli.html").read_text()
    root = typer.main.get_command(app)
    names = []
    for name, cmd in root.commands.items():
        names += [f"{name} {sub}" for sub in cmd.commands] if hasattr(cmd, "commands") else [name]
    for name in names:
        assert f"beamgyro {name}" in cli, name
    assert (out / "api" / "generated" / "beamgyro.validity.html").exists()
