"""Inside the solver: its modules import each other without a circle (Result has its own module,
solver/result.py). Read from the source with ast, so that an import inside a function (a lazy one)
counts. The layers between the folders (and matplotlib only in the face): tests/test_layers.py."""
from __future__ import annotations

import ast
from pathlib import Path

SOLVER = Path(__file__).resolve().parent.parent / "solver"
PACKAGE = "blindgrasp.solver"


def imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(absolute module name, the names taken from it, line) of every import in the file, at any
    depth (functions included); relative imports resolved against blindgrasp.solver."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:                      # relative to blindgrasp.solver (no subpackages hold code)
                base = PACKAGE + ("." + base if base else "")
            out.append((base, [a.name for a in node.names], node.lineno))
    return out


def solver_graph(folder: Path = SOLVER) -> dict[str, dict[str, int]]:
    """module -> {solver module it imports: line}. '__init__' is the package: `from . import events`
    needs the submodule only, `from blindgrasp.solver import Result` the package's namespace."""
    modules = {p.stem for p in folder.glob("*.py")}
    graph = {}
    for m in sorted(modules):
        edges = {}
        for base, names, line in imports(folder / f"{m}.py"):
            if base == PACKAGE:
                targets = [n if n in modules else "__init__" for n in names] or ["__init__"]
            elif base.startswith(PACKAGE + "."):
                targets = [base[len(PACKAGE) + 1:].split(".")[0]]
            else:
                continue
            for target in targets:
                if target in modules and target != m:
                    edges.setdefault(target, line)
        graph[m] = edges
    return graph


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Every elementary circle found by a depth-first search (each reported once, from its least name)."""
    found = []

    def visit(path):
        for nxt in graph.get(path[-1], {}):
            if nxt == path[0]:
                found.append(path + [nxt])
            elif nxt not in path and nxt > path[0]:
                visit(path + [nxt])

    for start in sorted(graph):
        visit([start])
    return found


def test_the_walk_finds_lazy_imports_and_circles(tmp_path):
    """The checker itself: a circle closed by an import inside a function is found, a chain is not."""
    (tmp_path / "a.py").write_text("from .b import x\n")
    (tmp_path / "b.py").write_text("def f():\n    from blindgrasp.solver.c import y\n")
    (tmp_path / "c.py").write_text("import numpy\n\ndef g():\n    from . import a\n")
    (tmp_path / "d.py").write_text("from .a import x\nfrom blindgrasp.solver import Result\n")
    (tmp_path / "__init__.py").write_text("from .a import x\n")
    graph = solver_graph(tmp_path)
    assert graph == {"__init__": {"a": 1}, "a": {"b": 1}, "b": {"c": 2}, "c": {"a": 4},
                     "d": {"a": 1, "__init__": 2}}
    assert cycles(graph) == [["a", "b", "c", "a"]]
    (tmp_path / "c.py").write_text("import numpy\n")
    assert cycles(solver_graph(tmp_path)) == []


def test_no_import_circle_in_the_solver():
    graph = solver_graph()
    assert {"result", "simulate", "table", "prepared"} <= set(graph)
    assert "result" in graph["simulate"] and "result" in graph["prepared"]    # Result's one home
    assert "simulate" not in graph["table"] and "simulate" not in graph["result"]
    found = cycles(graph)
    assert not found, "import circles in solver/: " + "; ".join(
        " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(c, c[1:])) + f" -> {c[-1]}" for c in found)
