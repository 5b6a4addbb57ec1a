"""The documentation site builds with no warnings (``sphinx-build -W``), and its generated
CLI reference lists every command of the app and its API reference every public module and
name (issue 16: the site skeleton)."""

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
    assert (out / "api" / "generated" / "beamgyro.structure.validity.html").exists()
    _every_public_name_is_rendered(out / "api" / "generated")


def _every_public_name_is_rendered(generated: Path) -> None:
    """Every public module (outside the CLI, which the CLI reference covers) has a page, and
    every name of a module's ``__all__`` defined in that module is rendered there with its
    docstring (autodoc gives it the anchor ``id="<module>.<name>"``)."""
    import importlib
    import pkgutil

    import beamgyro

    missing = []
    for info in pkgutil.walk_packages(beamgyro.__path__, "beamgyro."):
        parts = info.name.split(".")
        if parts[1] == "cli" or any(p.startswith("_") for p in parts):
            continue
        page = generated / f"{info.name}.html"
        if not page.exists():
            missing.append(info.name)
            continue
        if info.ispkg:
            continue
        mod = importlib.import_module(info.name)
        html = page.read_text()
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name, None)
            if getattr(obj, "__module__", None) == info.name and \
                    f'id="{info.name}.{name}"' not in html:
                missing.append(f"{info.name}.{name}")
    assert not missing, f"not in the API reference: {missing}"
