"""`extends:` — a scenario file written as changes to another, and where every value came from.

    extends: paper_2d.yaml            # relative to this file; the base may extend another in turn
    components:
      tip1: {k: 1.0e5}                # mappings merge key by key (the rest of tip1 is the base's)
      tip2: {type: RigidTip}          # another type: the base's values it has too (r, alpha) stay, the
                                      # rest (k, c of a SoftTip) go
    connections: [...]                # lists and numbers replace the base's value
    initial: {free: null}             # null removes the base's entry

The extending file's entries override the base's; command-line overrides (`--set`) come after all
files. A chain of any length is allowed, a cycle is refused naming the files. Every value's origin
(file and line, or the `--set` that gave it) is kept in an `Origins` map, so that errors point
at the line a user must change and `blindgrasp show` says where each value came from.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import yamlfile
from .errors import ScenarioError


@dataclass(frozen=True)
class Origin:
    """Where a value was written: a file and line, or a command-line override."""

    file: str = ""
    line: int | None = None
    override: str = ""                # the `--set` item, when it came from the command line

    def __str__(self):
        if self.override:
            return f"--set {self.override}"
        return f"{self.file}:{self.line}" if self.line else self.file


def dotted(path: tuple) -> str:
    """('components', 'tip1', 'k') -> components.tip1.k; list items 1-based: connections[3]."""
    out = ""
    for part in path:
        out += f"[{part + 1}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


class Origins(dict):
    """path tuple -> Origin, for every mapping key and list item of the resolved document."""

    def __init__(self, *args, source: str = "<scenario>"):
        super().__init__(*args)
        self.source = source          # the file the user named (the top of an extends chain)

    def of(self, path: tuple) -> Origin | None:
        """Origin of the entry at path, or of the nearest enclosing entry that has one."""
        for k in range(len(path), 0, -1):
            if path[:k] in self:
                return self[path[:k]]
        return None

    def where(self, path: tuple) -> str:
        """`file:line: dotted.path` for a message; a base file or --set is named after the path."""
        name = dotted(path)
        o = self.of(tuple(path))
        if o is None:
            return f"{self.source}: {name}" if name else self.source
        if not o.override and o.file == self.source:
            return f"{self.source}:{o.line}: {name}" if name else f"{self.source}:{o.line}"
        return f"{self.source}: {name} (from {o})"

    def drop(self, path: tuple):
        """Forget the origins of path and everything below it (its value was replaced)."""
        for p in [p for p in self if p[:len(path)] == path]:
            del self[p]


def shown(path: Path) -> str:
    """A path as messages show it: relative to the working directory when that is shorter."""
    try:
        rel = os.path.relpath(path)
    except ValueError:                 # another drive (Windows)
        return str(path)
    return rel if len(rel) < len(str(path)) else str(path)


def resolve(path: Path, name: str | None = None, _chain: tuple = ()) -> tuple[dict, Origins, list[str]]:
    """-> (document with every `extends` applied, origins, the files read base first)."""
    name = name or str(path)
    real = path.resolve()
    if real in [r for r, _ in _chain]:
        cycle = " -> ".join([n for _, n in _chain] + [name])
        raise ScenarioError(f"{_chain[0][1]}: extends forms a cycle: {cycle}")
    data, lines = yamlfile.read(path, name)
    if data is None:
        raise ScenarioError(f"{name}: the file is empty; expected a scenario mapping (name, components, "
                            "connections, ...; see `blindgrasp schema` and scenarios/paper_2d.yaml)")
    if not isinstance(data, dict):
        raise ScenarioError(f"{name}: expected a mapping (name, components, connections, ...) at the top "
                            f"level, got {_kind(data)}")
    origins = Origins({p: Origin(name, line) for p, line in lines.items()}, source=name)
    base_ref = data.pop("extends", None)
    if base_ref is None:
        return data, origins, [name]
    if not isinstance(base_ref, str) or not base_ref.strip():
        raise ScenarioError(f"{origins.where(('extends',))}: expected the name of one scenario file "
                            f"(relative to this file), got {base_ref!r}")
    base_path = path.parent / base_ref
    base_name = shown(base_path)
    if not base_path.exists():
        raise ScenarioError(f"{origins.where(('extends',))}: no such file '{base_ref}' (looked for "
                            f"{base_name}, relative to {name})")
    base, base_origins, files = resolve(base_path, base_name, _chain + ((real, name),))
    del origins[("extends",)]
    merged = merge(base, data, base_origins, origins, ())
    base_origins.source = name
    return merged, base_origins, files + [name]


# Entries whose off is a value of its own (scenario.py _off): null, which removes an entry here and
# so falls back to the default, would silently mean the opposite of what a plain file's null meant.
OFF_KEYS = {("judgement", "friction_limit"), ("simulation", "max_wall_time")}


def refuse_null_off(path: tuple, where: str):
    """ScenarioError if null would remove one of OFF_KEYS."""
    if tuple(path) in OFF_KEYS:
        raise ScenarioError(f"{where}: null would remove {dotted(path)}, which then falls back to its default "
                            "(not off); write off to turn it off, or a number")


def merge(base: dict, child: dict, origins: Origins, child_origins: Origins, path: tuple) -> dict:
    """Deep-merge child into base (both modified): mappings key by key, anything else replaced,
    None removes the base's entry. A component given another `type` than the base's keeps the base's
    values of the parameters its new type also has and drops the others (a SoftTip's k and c when it
    becomes a RigidTip); the child's own keys are all kept (a k given with a RigidTip is an error,
    listing the parameters it has). `origins` (the base's) is updated to the result's."""
    for key, value in child.items():
        here = path + (key,)
        if value is None:
            refuse_null_off(here, child_origins.where(here))
            if key not in base:
                raise ScenarioError(f"{child_origins.where(here)}: null removes an entry of the base file, "
                                    "but the base has none here")
            del base[key]
            origins.drop(here)
        elif isinstance(value, dict) and isinstance(base.get(key), dict):
            origins[here] = child_origins[here]
            retyped = path == ("components",) and "type" in value and value["type"] != base[key].get("type")
            merge(base[key], value, origins, child_origins, here)
            if retyped:
                _keep_parameters_of(value["type"], base[key], value, origins, here)
        else:
            base[key] = value
            origins.drop(here)
            origins.update({p: o for p, o in child_origins.items() if p[:len(here)] == here})
    return base


def _keep_parameters_of(type_name, entry: dict, child: dict, origins: Origins, here: tuple):
    """Drop from a retyped component `entry` the base's keys that `type_name` does not accept."""
    from blindgrasp.components import COMPONENT_TYPES
    from .scenario import constructor_parameters
    cls = COMPONENT_TYPES.get(type_name) if isinstance(type_name, str) else None
    if cls is None:
        return                       # an unknown type: the schema check names it
    accepted = constructor_parameters(cls)
    for k in [k for k in entry if k != "type" and k not in child and k not in accepted]:
        del entry[k]
        origins.drop(here + (k,))


def _kind(value) -> str:
    return {list: "a list", str: "text", bool: "a boolean", int: "a number", float: "a number"}.get(
        type(value), type(value).__name__) + f" ({value!r:.60})"
