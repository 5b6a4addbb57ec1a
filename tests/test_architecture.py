"""The house rules of the layout (issue 23, docs/architecture.md), checked on the source:

* the import-linter layers contract of ``pyproject.toml`` is kept (function-level imports
  included: grimp sees every import statement);
* no module-level import cycle anywhere (stronger than the layers: it also covers modules of
  one package);
* no underscored name is imported from another package;
* nothing in the package imports a deprecated flat-layout path;
* every old path still works for one release, warns, and gives the same objects.
"""

from __future__ import annotations

import ast
import importlib
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import beamgyro
from beamgyro import _MOVED

SRC = Path(beamgyro.__file__).parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path):
    """(imported module, name or None, line) of every absolute beamgyro import in ``path``."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] == "beamgyro":
            for alias in node.names:
                yield node.module, alias.name, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "beamgyro":
                    yield alias.name, None, node.lineno


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


_STUBS = {f"beamgyro.{m}" for m in _MOVED} | {
    "beamgyro.rom.model", "beamgyro.dynamics.model", "beamgyro.dynamics.kernels",
    "beamgyro.gyro.kernels", "beamgyro.noise.kernels", "beamgyro.bifurcation.folds",
    "beamgyro.continuation.folds", "beamgyro.continuation.switching",
    "beamgyro.shooting.switching"}


def _sources() -> list[Path]:
    return [p for p in SRC.rglob("*.py") if _module_name(p) not in _STUBS]


def test_no_relative_imports_and_no_underscored_names_across_packages():
    bad = []
    for path in _sources():
        mod = _module_name(path)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        bad += [f"{mod}:{n.lineno}: relative import" for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom) and n.level]
        for target, name, line in _imports(path):
            if name and name.startswith("_") and not name.startswith("__") \
                    and _package(target) != _package(mod):
                bad.append(f"{mod}:{line}: imports {target}.{name}")
    assert not bad, "\n".join(bad)


def test_the_package_never_imports_a_deprecated_path():
    bad = [f"{_module_name(p)}:{line}: {target}" + (f".{name}" if name else "")
           for p in _sources() for target, name, line in _imports(p)
           if target in _STUBS or (name and f"{target}.{name}" in _STUBS)]
    assert not bad, "\n".join(bad)


def test_no_import_cycle_between_modules():
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph("beamgyro")
    edges = {m: set(graph.find_modules_directly_imported_by(m)) - _STUBS
             for m in graph.modules if m not in _STUBS}
    # Tarjan's strongly connected components, iteratively
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles = []
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(edges[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in edges:
                    continue
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(edges[w])))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        cycles.append(sorted(comp))
    assert not cycles, cycles


def test_the_layers_contract_is_kept():
    exe = shutil.which("lint-imports")
    if exe is None:
        pytest.skip("import-linter is not installed (pip install '.[test]')")
    proc = subprocess.run([exe], capture_output=True, text=True, cwd=SRC.parents[1])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "1 kept, 0 broken" in proc.stdout


def test_the_layers_contract_can_fail(tmp_path):
    """The contract sees a function-level import of a higher layer (a copy of the package
    with one such import added is broken)."""
    exe = shutil.which("lint-imports")
    if exe is None:
        pytest.skip("import-linter is not installed (pip install '.[test]')")
    copy = tmp_path / "src"
    shutil.copytree(SRC, copy / "beamgyro",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.json"))
    groups = copy / "beamgyro" / "structure" / "groups.py"
    groups.write_text(groups.read_text() + "\n\ndef _late():\n"
                      "    from beamgyro.rom.build import rom_at\n\n    return rom_at\n")
    shutil.copy(SRC.parents[1] / "pyproject.toml", tmp_path / "pyproject.toml")
    env = {"PYTHONPATH": str(copy), "PATH": str(Path(exe).parent)}
    proc = subprocess.run([exe], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode != 0
    assert "beamgyro.structure.groups" in proc.stdout and "broken" in proc.stdout


@pytest.mark.parametrize("old", sorted(_STUBS))
def test_old_paths_warn_and_give_the_same_objects(old):
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stub = importlib.import_module(old)
    assert any(issubclass(w.category, DeprecationWarning) and old in str(w.message)
               for w in caught), [str(w.message) for w in caught]
    names = dir(stub)
    assert names, old
    for name in names:
        value = getattr(stub, name)
        homes = [importlib.import_module(m) for m in str(caught[0].message).split(" moved to ")[1]
                 .split(";")[0].split(" / ")]
        assert any(getattr(h, name, object()) is value for h in homes), (old, name)
    with pytest.raises(AttributeError, match="no attribute"):
        stub.no_such_name_here  # noqa: B018


def test_public_api_reachable():
    import beamgyro as bg

    for sub in bg.SUBPACKAGES:
        assert getattr(bg, sub).__name__ == f"beamgyro.{sub}"
    for name in bg.__all__:
        assert getattr(bg, name) is not None
    assert set(bg.__all__) | set(bg.SUBPACKAGES) <= set(dir(bg))
    with pytest.raises(AttributeError):
        bg.no_such_thing  # noqa: B018
    from beamgyro.rom.build import rom_at
    from beamgyro.rom.reduced import ReducedOrderModel

    assert bg.rom_at is rom_at and bg.ReducedOrderModel is ReducedOrderModel


def test_the_command_line_starts_light():
    """``import beamgyro.cli`` (every command, ``--help`` too) loads none of the heavy
    libraries: the layers import the ROM, SciPy and numba where they are used (a layout
    change once put SciPy on the path of ``--help`` through rom.build)."""
    code = ("import sys, beamgyro.cli\n"
            "print(sorted(m for m in ('scipy', 'numba', 'matplotlib', 'sympy', 'xarray', 'pint')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out
