"""Paths into the scenario schema (the pydantic models): the keys allowed at a path, a field's
description, and a ValidationError turned into messages that name the file, line and key path."""
from __future__ import annotations

import inspect
import re
from typing import Any

from pydantic import BaseModel, ValidationError

from .errors import suggest
from .extends import Origins, dotted


def constructor_parameters(cls) -> dict[str, Any]:
    """The scenario keys a component type accepts: its constructor's parameters -> default."""
    sig = inspect.signature(cls.__init__)
    return {p: v.default for p, v in sig.parameters.items() if p not in ("self", "name")
            and v.kind not in (v.VAR_POSITIONAL, v.VAR_KEYWORD)}


def fields_at(root: type[BaseModel], path) -> list[str]:
    """The keys the schema allows at a path of nested sections ([] if it is not a section)."""
    model = root
    for part in path:
        field = model.model_fields.get(part) if isinstance(part, str) else None
        ann = getattr(field, "annotation", None)
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return []
        model = ann
    return list(model.model_fields)


def field_description(root: type[BaseModel], loc) -> str:
    """The description of the field at loc, for a message."""
    model = root
    for part in loc:
        field = model.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return ""
        if not (isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)):
            return field.description or ""
        model = field.annotation
    return ""


def schema_message(root: type[BaseModel], err: ValidationError, origins: Origins) -> str:
    """A pydantic ValidationError as one message per problem: file:line: key.path: what was expected."""
    msgs = []
    for e in err.errors():
        loc, kind = tuple(e["loc"]), e["type"]
        if kind == "extra_forbidden":
            fields = fields_at(root, loc[:-1])
            msgs.append(f"{origins.where(loc)}: unknown key '{loc[-1]}'{suggest(loc[-1], fields)}; "
                        f"expected one of: {', '.join(fields)}")
        elif kind == "missing":
            section = f"in {dotted(loc[:-1])}" if loc[:-1] else "at the top level"
            msgs.append(f"{origins.where(loc[:-1])}: the required key '{loc[-1]}' is missing {section}")
        elif loc[:1] == ("connections",) and len(loc) == 2:
            msgs.append(f"{origins.where(loc)}: expected a pair [component.port, component.port], "
                        f"got {e['input']!r}")
        else:
            msg = e["msg"].removeprefix("Value error, ").replace("Input should be", "expected")
            msg = re.sub(r"^expected (greater|less)", r"expected a value \1", msg)
            if kind == "dict_type":
                msg = "expected a mapping"
            got = "" if "got" in msg else f", got {e['input']!r}"
            what = field_description(root, loc)
            msgs.append(f"{origins.where(loc)}: {msg}{got}" + (f" ({what})" if what else ""))
    return msgs[0] if len(msgs) == 1 else "\n  ".join([f"{origins.source}: {len(msgs)} problems:"] + msgs)


def is_section(root: type[BaseModel], path) -> bool:
    """Does the schema have a mapping (a model or a dict) at this path of fixed keys?"""
    if path[-1] not in fields_at(root, path[:-1]):
        return False
    ann = root
    for part in path:
        ann = ann.model_fields[part].annotation
    return getattr(ann, "__origin__", ann) is dict or isinstance(ann, type) and issubclass(ann, BaseModel)
