"""Imports point down the layers (DESIGN.md §3: case -> solver -> coupling -> dem/fem), late imports included.

Every ``femdem.X`` import in the package, at module level or inside a function, must go to a package of a lower
layer than the importing one (or stay inside its own package). Two exceptions, both layers of wiring rather than of
method: the helpers of layer 0 (errors, threads, progress, the JIT cache) may import one another, and the
command-line modules (``cli.py`` and ``*_cli.py``) sit on top together: they only wire a command to its
implementation.
"""

from __future__ import annotations

import ast
from pathlib import Path

import femdem

ROOT = Path(femdem.__file__).parent

#: package -> layer, lowest first
LAYERS = {
    "__init__": 0, "errors": 0, "threads": 0, "progress": 0, "jit_cache": 0,
    "io": 1,
    "dem": 2, "fem": 2, "contact": 2,
    "materials": 3, "reinforcement": 3, "coupling": 3,
    "adaptive": 4, "parallel": 4,
    "solver": 5,
    "case": 6,
    "studies": 7,
    "bench": 8,
    "cli": 9,
}


def _layer(path: Path) -> tuple[str, int]:
    rel = path.relative_to(ROOT).parts
    package = rel[0][:-3] if len(rel) == 1 else rel[0]
    if path.name == "cli.py" or path.name.endswith("_cli.py"):
        return package, LAYERS["cli"]
    return package, LAYERS[package]


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module
        elif isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}:{node.lineno}: relative import; use femdem.<package>")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def upward_imports() -> list[str]:
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        package, layer = _layer(path)
        for line, module in _imports(path):
            parts = module.split(".")
            if parts[0] != "femdem" or len(parts) < 2 or parts[1] == package:
                continue
            target = LAYERS.get(parts[1])
            assert target is not None, f"{path}:{line}: {module}: package missing from LAYERS"
            if target > layer or (target == layer and layer not in (0, LAYERS["cli"])):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module} (layer {target}, not below {layer})")
    return bad


def test_every_package_has_a_layer():
    packages = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    packages |= {p.stem for p in ROOT.glob("*.py")}
    assert packages <= set(LAYERS), packages - set(LAYERS)


def test_imports_point_down_the_layers():
    assert upward_imports() == []


def test_the_check_catches_an_upward_import(tmp_path, monkeypatch):
    """The check is not vacuous: a dem module importing the solver is reported."""
    fake = tmp_path / "femdem"
    (fake / "dem").mkdir(parents=True)
    (fake / "solver").mkdir()
    for d in (fake, fake / "dem", fake / "solver"):
        (d / "__init__.py").write_text("")
    (fake / "dem" / "bad.py").write_text("def f():\n    from femdem.solver.parts import DEMPart\n")
    monkeypatch.setattr(__import__(__name__), "ROOT", fake)
    assert upward_imports() == ["dem/bad.py:2 imports femdem.solver.parts (layer 5, not below 2)"]
