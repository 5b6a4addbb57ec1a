"""The README's Python example runs as written (documentation must stay true)."""

import re
from pathlib import Path


def test_readme_python_example_runs():
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has no Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    fr = namespace["fr"]
    assert fr.success and fr.n_points > 10
    assert namespace["p"].center_deflection == 1.0 / 3.0


def test_readme_shell_examples_parse_as_pasted_in_bash(tmp_path):
    """Each ```bash block, pasted into bash, passes the words we mean to ``beamgyro``.

    ``beamgyro`` (and ``python``, ``ruff``, ``dask``, ``sphinx-build``) are replaced by a shell
    function
    that records its arguments; an unquoted ``>=`` or ``<=`` would be a redirection in bash
    (issue 22: ``--constraint pull_in_margin>=2`` wrote a file ``=2``), so the check is that
    no file other than the record appears and every recorded argument is one the block spells.
    """
    import shlex
    import subprocess

    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    record = tmp_path / "record"
    stubs = "".join(f'{name}() {{ printf "%s\\n" "$@" >> "{record}"; echo "--" >> "{record}"; }}\n'
                    for name in ("beamgyro", "python", "ruff", "dask", "sphinx-build"))
    for block in blocks:
        cwd = tmp_path / "cwd"
        cwd.mkdir()
        record.write_text("")
        subprocess.run(["bash", "-c", stubs + block], cwd=cwd, check=True, timeout=30)
        assert not list(cwd.iterdir()), (block, [p.name for p in cwd.iterdir()])
        words = {w for line in block.replace("\\\n", " ").splitlines()
                 for w in shlex.split(line, comments=True)}
        args = [a for a in record.read_text().splitlines() if a != "--"]
        assert args and set(args) <= words, set(args) - words
        cwd.rmdir()
