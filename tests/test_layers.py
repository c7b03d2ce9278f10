"""The layer diagram (README "Layout", DESIGN.md): an import only points down, nothing below the face
imports matplotlib (the circles inside solver/: tests/test_solver_imports.py). Every import
counts, a function's lazy one too (it is a dependency all the same)."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = {"components": 0, "solver": 1, "fmu": 2, "cosim": 3, "blindgrasp": 4}   # folder -> height
PACKAGE = {"components": "blindgrasp.components", "solver": "blindgrasp.solver", "fmu": "blindgrasp.fmu",
           "cosim": "blindgrasp.cosim", "blindgrasp": "blindgrasp"}


def modules():
    """(folder, module name, path) of every Python file of the package."""
    for folder, package in PACKAGE.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            yield folder, ".".join([package, *parts]), path


def imports(name: str, path: Path) -> set[str]:
    """The modules `path` (module `name`) imports, relative imports resolved, anywhere in the file."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)    # `from . import x`: x may be a module
    return out


def layer_of(module: str):
    """The folder whose package holds `module` (the longest matching import name), or None."""
    best = None
    for folder, package in PACKAGE.items():
        if (module == package or module.startswith(package + ".")) and (best is None or len(package) > len(PACKAGE[best])):
            best = folder
    return best


ALL = list(modules())


@pytest.mark.parametrize("folder, name, path", ALL, ids=[n for _, n, _ in ALL])
def test_imports_point_down(folder, name, path):
    up = sorted(m for m in imports(name, path) if layer_of(m) and LAYERS[layer_of(m)] > LAYERS[folder])
    assert not up, f"{path.relative_to(ROOT)} imports {up}: above its layer ({folder})"
    if folder != "blindgrasp":
        plotting = sorted(m for m in imports(name, path) if m.split(".")[0] == "matplotlib")
        assert not plotting, f"{path.relative_to(ROOT)} imports {plotting}: figures are the face's"


def test_the_walker_sees_lazy_and_relative_imports(tmp_path):
    """The check can fail: a lazy relative import of the face from a solver module is found."""
    src = tmp_path / "x.py"
    src.write_text("def f():\n    from ..scenario import Scenario\n    import matplotlib.pyplot\n")
    found = imports("blindgrasp.solver.x", src)
    assert "blindgrasp.scenario" in found and layer_of("blindgrasp.scenario") == "blindgrasp"
    assert "matplotlib.pyplot" in found
