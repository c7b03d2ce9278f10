"""Command-line overrides of a scenario, `--set key.path=value`, applied to the resolved document."""
from __future__ import annotations

import re

from pydantic import BaseModel

from blindgrasp.components import COMPONENT_TYPES

from . import yamlfile
from .errors import ScenarioError, suggest
from .extends import Origin, Origins, dotted, refuse_null_off
from .model_paths import constructor_parameters, fields_at, is_section


_ITEM = re.compile(r"^(\w+)\[(\d+)\]$")


def apply_override(data: dict, origins: Origins, item: str, root: type[BaseModel]):
    """`a.b.c=value` (value parsed as YAML), a command-line override of the resolved document.

    The path follows the document's mappings (a section of the schema is created if the file has
    none); in initial.values/free the rest is a state name (`initial.values.object.v[1]=0.1`); a
    final `key[k]` sets one entry of a list; `null` removes the entry."""
    key, sep, raw = item.partition("=")
    source = origins.source
    if not sep or not key.strip():
        raise ScenarioError(f"override '{item}': expected key.path=value, e.g. simulation.stop_time=10")
    value, _ = yamlfile.parse(raw, f"override '{item}'")
    node, path, parts = data, (), key.strip().split(".")
    while len(parts) > 1 and path not in (("initial", "values"), ("initial", "free")):
        head = parts[0]
        if isinstance(node.get(head), dict):
            node, path = node[head], path + (parts.pop(0),)
        elif head not in node and (is_section(root, path + (head,)) or head in _accepted(node, path)):
            node[head] = {}
            node, path = node[head], path + (parts.pop(0),)
        else:
            raise ScenarioError(_bad_path(item, node, path, head, source, root))
    last = ".".join(parts)
    m = _ITEM.match(last) if path[:1] != ("initial",) else None
    if m and isinstance(node.get(m.group(1)), list):
        seq, k = node[m.group(1)], int(m.group(2))
        if not 1 <= k <= len(seq):
            raise ScenarioError(f"override '{item}': {dotted(path + (m.group(1),))} in {source} has "
                                f"{len(seq)} entries; expected an index 1 .. {len(seq)}")
        seq[k - 1] = value
        here = path + (m.group(1), k - 1)
    elif value is None:
        refuse_null_off(path + (last,), f"override '{item}'")
        if last not in node:
            raise ScenarioError(f"override '{item}': null removes an entry, but {source} has no "
                                f"{dotted(path + (last,))}")
        del node[last]
        origins.drop(path + (last,))
        return
    else:
        node[last] = value
        here = path + (last,)
    origins.drop(here)
    origins[here] = Origin(override=item)


def _accepted(node, path) -> set[str]:
    """The keys a component's type accepts, at components.<name> (else none): a mapping-valued one the
    file lacks (a controller's own model of a finger, `finger1: {lengths: [...]}`) is created by --set."""
    cls = COMPONENT_TYPES.get(node.get("type")) if len(path) == 2 and path[0] == "components" else None
    return set(constructor_parameters(cls)) if cls is not None else set()


def _bad_path(item, node, path, head, source, root) -> str:
    if head in node:
        return (f"override '{item}': {dotted(path + (head,))} in {source} is {type(node[head]).__name__}, "
                "not a section with keys")
    if path == ("components",):
        return (f"override '{item}': no component '{head}' in {source}{suggest(head, node)} "
                f"(components: {', '.join(node)})")
    known = sorted(set(node) | set(fields_at(root, path)) | _accepted(node, path))
    inside = f"in {dotted(path)} " if path else "at the top level "
    return (f"override '{item}': no key '{head}' {inside}of {source}{suggest(head, known)}"
            f" (keys: {', '.join(known)})")
