"""Reading scenario YAML: PyYAML's safe loader, made strict.

- plain data only: mappings, lists, text, numbers, booleans, null. A tag that would construct
  anything else (`!!python/object/apply:...`, `!!binary`, dates) is refused, nothing is built;
- no duplicate keys (YAML says keys are unique; PyYAML would keep the last), keys are text;
- numbers as YAML 1.2 reads them: `1e-3` and `3.0e5` are numbers (YAML 1.1 reads them as text);
- limits, checked before the document is built: MAX_BYTES of text, MAX_DEPTH levels of nesting
  (checked while composing, so a deep document is refused before Python recursion runs out) and
  MAX_NODES nodes once aliases are expanded (a few lines of anchors can stand for billions).

`read(path)` and `parse(text, name)` return the data and the line of every key and list item,
`{("components", "tip1", "k"): 31, ...}`, so that later errors can point into the file.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.resolver import Resolver

from .errors import ScenarioError

if yaml.__with_libyaml__:
    from yaml.cyaml import CParser

MAX_BYTES = 1 << 20          # 1 MiB of text; the paper's scenario is 5 kB
MAX_DEPTH = 32               # levels of nesting; a scenario uses 5
MAX_NODES = 100_000          # nodes after alias expansion; a scenario has about 300

_STD = "tag:yaml.org,2002:"
ALLOWED_TAGS = {_STD + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "merge")}
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


if yaml.__with_libyaml__:
    class _Safe(Composer, CParser, SafeConstructor, Resolver):
        """SafeLoader on libyaml's scanner and parser (Scenario.load of paper_3d.yaml: 3.8 ms instead
        of 14.5): the composer stays PyYAML's, so the depth check below still runs before any
        recursion."""

        def __init__(self, stream):
            CParser.__init__(self, stream)
            Composer.__init__(self)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)
else:
    _Safe = yaml.SafeLoader


class _Loader(_Safe):
    """SafeLoader refusing duplicate keys, non-text keys and documents nested beyond MAX_DEPTH."""

    def __init__(self, stream, name):
        super().__init__(stream)
        self.name = name
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _too_deep(self.name, self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == _STD + "merge":
                    continue
                line = key_node.start_mark.line + 1
                if key_node.tag != _STD + "str":
                    raise ScenarioError(f"{self.name}:{line}: key {key_node.value!r} is read as "
                                        f"{_short(key_node.tag)[2:]}, expected text (quote it: YAML 1.1 "
                                        "reads yes/no/on/off as booleans)")
                if key_node.value in seen:
                    raise ScenarioError(f"{self.name}:{line}: duplicate key '{key_node.value}' (first at "
                                        f"line {seen[key_node.value]}); each key may appear once")
                seen[key_node.value] = line
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        text = str(node.value).replace("_", "")
        if ":" in text or re.match(r"^[-+]?0[0-7]+$", text):     # YAML 1.1 sexagesimal / octal
            raise ScenarioError(f"{self.name}:{node.start_mark.line + 1}: {node.value!r} is ambiguous (YAML 1.1 "
                                "reads it as base 60 or octal); write the number without ':' or a leading 0, "
                                "or quote it if text is meant")
        return super().construct_yaml_int(node)


_Loader.add_constructor(_STD + "int", _Loader.construct_yaml_int)
_Loader.add_implicit_resolver(_STD + "float", _FLOAT_12, list("-+0123456789."))


def _too_deep(name, mark) -> ScenarioError:
    return ScenarioError(f"{name}:{mark.line + 1}: nested deeper than {MAX_DEPTH} levels "
                         "(the limit for scenario files; a scenario needs about 5)")


def _short(tag: str) -> str:
    return "!!" + tag[len(_STD):] if tag.startswith(_STD) else tag


def _children(node):
    if isinstance(node, SequenceNode):
        return node.value
    if isinstance(node, MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _check_graph(root, name):
    """Tags, expanded size and depth of the node graph (aliases shared), without recursion."""
    size, depth, open_ = {}, {}, set()
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            open_.discard(key)
            kids = _children(node)
            size[key] = 1 + sum(size[id(c)] for c in kids)
            depth[key] = 1 + max((depth[id(c)] for c in kids), default=0)
            line = node.start_mark.line + 1
            if size[key] > MAX_NODES:
                raise ScenarioError(f"{name}:{line}: the document expands to more than {MAX_NODES} nodes "
                                    "(through aliases); the limit for scenario files")
            if depth[key] > MAX_DEPTH:
                raise ScenarioError(f"{name}:{line}: nested deeper than {MAX_DEPTH} levels once aliases are "
                                    "expanded (the limit for scenario files)")
            continue
        if key in size:
            continue
        if key in open_:
            raise ScenarioError(f"{name}:{node.start_mark.line + 1}: an alias refers to a node that contains "
                                "it (a recursive structure); scenario data must be a tree")
        if node.tag == _STD + "timestamp" and isinstance(node, ScalarNode) and not node.style:
            raise ScenarioError(f"{name}:{node.start_mark.line + 1}: {node.value!r} reads as a date; "
                                "expected a number or, quoted, text")
        if node.tag not in ALLOWED_TAGS:
            raise ScenarioError(f"{name}:{node.start_mark.line + 1}: the YAML tag '{_short(node.tag)}' is not "
                                "allowed: a scenario holds plain data (mappings, lists, numbers, text), "
                                "nothing is constructed from it")
        open_.add(key)
        stack.append((node, True))
        stack += [(c, False) for c in _children(node) if id(c) not in size]


def _lines(node, path=(), out=None):
    """(key, key, index, ...) -> line (1-based) of every mapping key and list item."""
    out = {} if out is None else out
    if isinstance(node, MappingNode):
        for k, v in node.value:
            if isinstance(k, ScalarNode) and k.tag == _STD + "str":
                out[path + (k.value,)] = k.start_mark.line + 1
                _lines(v, path + (k.value,), out)
    elif isinstance(node, SequenceNode):
        for i, v in enumerate(node.value):
            out[path + (i,)] = v.start_mark.line + 1
            _lines(v, path + (i,), out)
    return out


def dump(data) -> str:
    """data as block YAML in its own key order (libyaml's emitter where there is one: the same text,
    4x faster; the resolved scenario is written for every Problem)."""
    return yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False,
                     default_flow_style=None)


def parse(text: str, name: str):
    """-> (data, lines) of one YAML document; ScenarioError naming `name` and the line if it is not
    plain, well-formed data within the limits."""
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise ScenarioError(f"{name}: {len(text.encode('utf-8', 'surrogatepass'))} bytes, above the "
                            f"{MAX_BYTES} bytes a scenario file may have")
    loader = _Loader(text, name)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, {}
        _check_graph(node, name)
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        if mark and "maximum nesting depth" in (err.problem or ""):    # libyaml's own limit (1000),
            raise _too_deep(name, mark) from None                      # met while it scans ahead
        where = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark else name
        what = " ".join(s for s in (err.context, err.problem) if s)
        raise ScenarioError(f"{where}: not valid YAML: {what}") from None
    except yaml.YAMLError as err:
        raise ScenarioError(f"{name}: not valid YAML: {err}") from None
    finally:
        loader.dispose()
    return data, _lines(node)


def read(path: Path, name: str | None = None):
    """-> (data, lines) of a scenario file, refusing what is not a readable text file of plain data."""
    name = name or str(path)
    if path.is_dir():
        raise ScenarioError(f"{name}: is a directory; expected a scenario YAML file "
                            f"(e.g. {Path(name) / 'scenario.yaml'} or one of scenarios/*.yaml)")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ScenarioError(f"{name}: {size} bytes, above the {MAX_BYTES} bytes a scenario file may have")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{name}: no such scenario file") from None
    except OSError as err:
        raise ScenarioError(f"{name}: cannot be read ({err.strerror or err})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise ScenarioError(f"{name}:{line}: not UTF-8 text (byte {raw[err.start]:#04x} at offset {err.start}); "
                            "expected a YAML file in UTF-8") from None
    return parse(text, name)
