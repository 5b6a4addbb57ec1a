"""The tutorials run as written: every ```bash block of ``docs/tutorials/*.md``, in order, in an
empty folder, with ``bash -e -o pipefail`` (issue 16)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

TUTORIALS = sorted((Path(__file__).resolve().parents[1] / "docs" / "tutorials").glob("*.md"))
_BLOCK = re.compile(r"^```bash\n(.*?)^```", re.S | re.M)


def blocks(path: Path) -> list[str]:
    """The shell blocks of a tutorial page, in order."""
    return _BLOCK.findall(path.read_text())


def test_blocks_are_found():
    assert blocks(TUTORIALS[0]) or any(blocks(p) for p in TUTORIALS)
    page = "text\n```bash\necho one\n```\nmore\n```python\nx\n```\n```bash\necho two\n```\n"
    assert _BLOCK.findall(page) == ["echo one\n", "echo two\n"]


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in TUTORIALS if blocks(p)],
                         ids=lambda p: p.stem)
def test_tutorial_runs_as_written(page, tmp_path):
    for k, block in enumerate(blocks(page)):
        proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", block], cwd=tmp_path,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (f"{page.name}, block {k + 1}:\n{block}\n"
                                      f"{proc.stderr[-2000:]}")
