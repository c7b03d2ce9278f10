"""Parameters a sweep computes from others per case: `derived: {object.I: "{object.M} * ((2 *
{object.l1})**2 + {object.h}**2) / 12"}` keeps a rectangle's inertia with its swept mass and width.

An expression is arithmetic only (+ - * / **, unary -, numbers) over `{component.parameter}` (or any
scenario path a sweep may set); each name takes the case's value: its axis's, else the sweep's `set:`,
else the base scenario's. Read with ast, never eval'd.
"""
from __future__ import annotations

import ast
import operator
import re
from dataclasses import dataclass

_NAME = re.compile(r"\{([^{}]+)\}")
_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
           ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


@dataclass(frozen=True)
class Derived:
    path: str                 # what it sets (components.object.I)
    text: str                 # the expression as written
    names: tuple[str, ...]    # the paths it reads, in the order of the tree's _v0, _v1, ...
    tree: ast.Expression

    def value(self, lookup) -> float:
        """The expression with lookup(path) -> float for every name."""
        values = [lookup(n) for n in self.names]
        return float(_evaluate(self.tree.body, values))


def parse(path: str, text, where: str, resolve) -> Derived:
    """A Derived from `text`; resolve(name) -> the scenario path of a {name} (a ValueError-free
    function that raises the sweep's own error for an unknown one)."""
    if not isinstance(text, str) or not _NAME.search(text):
        raise ValueError(f"{where}: expected an expression over {{component.parameter}} names, e.g. "
                         f"\"{{object.M}} * {{object.h}}**2 / 12\", got {text!r}")
    names = []

    def name(m):
        names.append(resolve(m.group(1).strip()))
        return f"_v{len(names) - 1}"
    try:
        tree = ast.parse(_NAME.sub(name, text), mode="eval")
    except SyntaxError:
        raise ValueError(f"{where}: {text!r} is not an arithmetic expression") from None
    for node in ast.walk(tree):
        ok = isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Load, *_BINARY, *_UNARY)) or \
            (isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool)) or \
            (isinstance(node, ast.Name) and re.fullmatch(r"_v\d+", node.id))
        if not ok:
            raise ValueError(f"{where}: {text!r}: only numbers, {{names}}, + - * / ** and parentheses are "
                             f"allowed (found {type(node).__name__})")
    return Derived(path, text, tuple(names), tree)


def _evaluate(node, values):
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Name):
        return values[int(node.id[2:])]
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](_evaluate(node.operand, values))
    return _BINARY[type(node.op)](_evaluate(node.left, values), _evaluate(node.right, values))
