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
