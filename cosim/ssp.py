"""SSP 1.0 archives (Modelica Association Project "System Structure and Parameterization"): read one
into the mapping of a `cosimulation:` section, write one from FMUs, connections and parameter sets.

An SSP is a zip with SystemStructure.ssd at its root (the system: components, their connectors,
connections, parameter bindings, DefaultExperiment), the FMUs (resources/*.fmu) and parameter sets
(*.ssv, ssv:ParameterSet). Both files are validated against the SSP 1.0 XSDs fmpy ships
(fmpy/ssp/schema).

read_ssp(path, workdir) -> {"slaves": {name: {"fmu": absolute path, "parameters": {var: value},
                                              "interface": "cs" | "me" (only where the SSD says)}},
                            "connections": [["a.y", "b.u"], ...],
                            "start_time": .., "stop_time": .., "step": .., "algorithm": .., "order": [..]}
(keys whose value the SSP does not give are left out: the FMUs' DefaultExperiment applies).
What it runs: one flat ssd:System of FMU components (ssd:Component, type
application/x-fmu-sharedlibrary, source a relative URI inside the archive); ssd:Connections between
an output and an input connector of two components (start and end in either order: the connectors'
kinds say the direction); a component output exposed on an output connector of the system is left
alone (the master records every output anyway); ssd:ParameterBindings on a component (bare
variable names) or on the system (names "component.variable"), each an .ssv (source, relative to the
SSD, or with sourceBase="component" inside the FMU) or an inline ssv:ParameterSet, later bindings
and the system's taking precedence (the XSD's documentation of ParameterBinding); Real, Integer,
Boolean and Enumeration (by item name) values.
It refuses, naming the SSD element and its line: nested systems and signal dictionaries, components
that are SSDs/SSPs or not in the archive, connectors the FMU does not have, connections to unknown
elements or connectors, connections with a transformation or between different units (no unit
conversion is done), parameter and inout connections, a system input connector (nothing inside a
flat system drives it), a parameter mapping (.ssm), a parameter value in a unit other than the
variable's, and values for variables that are not parameters. Names a parameter set gives that the
FMU does not have are ignored, as SSP 1.0 says, with a warning (SspWarning) naming them.

Step size. SSP 1.0 has no element for the master's communication step; the convention here: an
ssc:Annotation of type "org.blindgrasp.cosimulation" on ssd:DefaultExperiment holding
<bg:CoSimulation stepSize=".." algorithm="gauss-seidel|jacobi" order="a b"/> (namespace BG_NS).
write_ssp also writes OMSimulator's annotation (type "org.openmodelica" on the system,
oms:SimulationInformation/oms:FixedStepMaster stepSize), which read_ssp falls back to.
"""
from __future__ import annotations

import os
import shutil
import warnings
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse

from lxml import etree

from blindgrasp.solver.files import atomic_path

from .slave import CosimError

__all__ = ["ANNOTATION", "BG_NS", "SspError", "SspWarning", "parameter_values", "read_ssp", "schema",
           "write_ssp"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
ANNOTATION = "org.blindgrasp.cosimulation"
BG_NS = "urn:blindgrasp:ssp:cosimulation:1"
OMS_TYPE = "org.openmodelica"
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
ALGORITHMS = ("gauss-seidel", "jacobi")
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# FMI variable type -> the SSP connector / parameter type
_SSP_TYPE = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Integer": "Integer", "Boolean": "Boolean",
             "Enumeration": "Enumeration", "String": "String", "Binary": "Binary",
             **{f"{s}Int{b}": "Integer" for s in ("", "U") for b in (8, 16, 32, 64)}}
_KIND = {"input": "input", "output": "output", "parameter": "parameter", "structuralParameter": "parameter",
         "calculatedParameter": "calculatedParameter"}


class SspError(CosimError):
    """An SSP archive that cannot be read or run as it is, or one that cannot be written."""


class SspWarning(UserWarning):
    """Something in an SSP that SSP 1.0 says to ignore and that is ignored (e.g. unknown parameter names)."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def schema(name: str = "SystemStructureDescription.xsd") -> etree.XMLSchema:
    """The SSP 1.0 XML schema `name` (fmpy's copy: fmpy/ssp/schema)."""
    import fmpy.ssp
    return etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))


def _validate(root, xsd: str, where: str):
    s = schema(xsd)
    if not s.validate(root):
        errors = "; ".join(f"line {e.line}: {e.message}" for e in list(s.error_log)[:3])
        raise SspError(f"{where}: not valid against the SSP 1.0 schema {xsd}: {errors}")


def _where(file: str, el) -> str:
    """'<file>: ssd:Component 'plant' (line 12)': an element as the errors name it."""
    prefix = next((p for p, uri in NS.items() if el.tag.startswith(f"{{{uri}}}")), "?")
    tag = etree.QName(el).localname
    name = el.get("name")
    return f"{file}: {prefix}:{tag}" + (f" '{name}'" if name else "") + f" (line {el.sourceline})"


# ---------------------------------------------------------------------------------------- units


def _fmu_units(md) -> dict[str, tuple]:
    """The FMU's unit definitions: name -> (factor, offset, exponents) where it gives a BaseUnit."""
    out = {}
    for u in md.unitDefinitions or []:
        b = u.baseUnit
        if b is not None:
            out[u.name] = (float(b.factor), float(b.offset), tuple(int(getattr(b, k)) for k in BASE))
    return out


def _ssp_units(el) -> dict[str, tuple]:
    """An SSD's or SSV's Units element: name -> (factor, offset, exponents)."""
    out = {}
    if el is None:
        return out
    for u in el.findall("ssc:Unit", NS):
        b = u.find("ssc:BaseUnit", NS)
        out[u.get("name")] = (float(b.get("factor", 1)), float(b.get("offset", 0)),
                              tuple(int(b.get(k, 0)) for k in BASE))
    return out


def _same_unit(a: str | None, b: str | None, *tables: Mapping[str, tuple]) -> bool:
    """True when no conversion is needed: a unit missing on either side, equal names, or the same
    base unit (factor, offset and exponents) in one of the tables."""
    if not a or not b or a == b:
        return True
    ka = next((t[a] for t in tables if a in t), None)
    kb = next((t[b] for t in tables if b in t), None)
    return ka is not None and ka == kb


def _unit_of(v) -> str | None:
    """An FMU variable's unit: its own, else its declared type's."""
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) if dt is not None else None


# ----------------------------------------------------------------------------------------- read


def read_ssp(path: str | os.PathLike, workdir: str | os.PathLike) -> dict:
    """The SSP archive at `path` (or an unpacked one: a directory) unpacked into `workdir` and read
    into a `cosimulation:` mapping (see the module docstring); a clear SspError for what this master
    cannot run."""
    path = Path(path)
    root = _unpack(path, Path(workdir))
    ssd_file = root / SSD
    if not ssd_file.is_file():
        raise SspError(f"{path}: no {SSD} at the archive's root (an SSP holds its system there)")
    doc = _parse(ssd_file, "SystemStructureDescription.xsd", f"{path}: {SSD}")
    label = f"{path.name}: {SSD}"
    ssd_units = _ssp_units(doc.find("ssd:Units", NS))
    system = doc.find("ssd:System", NS)
    for el in system.findall("ssd:Elements/*", NS):
        tag = etree.QName(el).localname
        if tag != "Component":
            what = "a nested system" if tag == "System" else "a signal dictionary reference"
            raise SspError(f"{_where(label, el)}: {what} is not supported (one flat system of FMU components)")
    if system.find("ssd:SignalDictionaries", NS) is not None:
        raise SspError(f"{_where(label, system.find('ssd:SignalDictionaries', NS))}: signal dictionaries are "
                       "not supported")
    comps = {}
    for el in system.findall("ssd:Elements/ssd:Component", NS):
        c = _component(el, root, label, ssd_units)
        if c["name"] in comps:
            raise SspError(f"{_where(label, el)}: a second element of that name")
        comps[c["name"]] = c
    if not comps:
        raise SspError(f"{_where(label, system)}: has no ssd:Component (nothing to run)")
    sys_conn = {c.get("name"): c.get("kind") for c in system.findall("ssd:Connectors/ssd:Connector", NS)}
    connections = _connections(system, comps, sys_conn, label, ssd_units)
    # parameters: component bindings, then the system's (which take precedence)
    values: dict[str, dict] = {n: {} for n in comps}
    for name, c in comps.items():
        for b in c["element"].findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            for var, value, where in _binding(b, root, label, c["fmu"]):
                _assign(values, comps, name, var, value, where, ssd_units)
    for b in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for var, value, where in _binding(b, root, label, None):
            head, dot, rest = var.partition(".")
            if head not in comps or not dot:
                warnings.warn(f"{where}: parameter '{var}' names no component variable ('component.variable'); "
                              "ignored", SspWarning, stacklevel=2)
                continue
            _assign(values, comps, head, rest, value, where, ssd_units)
    slaves = {}
    for name, c in comps.items():
        spec = {"fmu": str(c["fmu"].resolve()), "parameters": {k: v[0] for k, v in values[name].items()}}
        if c["interface"]:
            spec["interface"] = c["interface"]
        slaves[name] = spec
    mapping = {"slaves": slaves, "connections": [list(p) for p in connections]}
    mapping.update(_experiment(doc, system, label, comps))
    return mapping


def _unpack(path: Path, workdir: Path) -> Path:
    if path.is_dir():
        return path
    if not path.is_file():
        raise SspError(f"{path}: no such file")
    if not zipfile.is_zipfile(path):
        raise SspError(f"{path}: not an SSP archive (a zip file with {SSD} at its root)")
    target = workdir / (path.stem + "_ssp")
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            p = PurePosixPath(info.filename)
            if p.is_absolute() or ".." in p.parts:
                raise SspError(f"{path}: archive member '{info.filename}' points outside the archive")
        z.extractall(target)
    return target


def _parse(file: Path, xsd: str, where: str):
    try:
        root = etree.parse(str(file)).getroot()
    except etree.XMLSyntaxError as err:
        raise SspError(f"{where}: not well-formed XML: {err}") from None
    _validate(root, xsd, where)
    return root


def _inside(root: Path, uri: str, where: str, what: str) -> Path:
    """A relative URI of the archive as a path under root."""
    u = urlparse(uri)
    if u.scheme or u.netloc or u.fragment:
        raise SspError(f"{where}: {what} '{uri}': only relative URIs to files inside the SSP are supported")
    rel = PurePosixPath(unquote(u.path))
    if rel.is_absolute() or ".." in rel.parts:
        raise SspError(f"{where}: {what} '{uri}' points outside the SSP")
    return root.joinpath(*rel.parts)


def _component(el, root: Path, label: str, ssd_units) -> dict:
    from fmpy import read_model_description

    name, where = el.get("name"), _where(label, el)
    if "." in name:
        raise SspError(f"{where}: component names may not contain '.' (the master names variables component.variable)")
    kind = el.get("type", FMU_TYPE)
    if kind != FMU_TYPE:
        raise SspError(f"{where}: type '{kind}': only FMU components ({FMU_TYPE}) are supported, not nested SSDs/SSPs")
    source = el.get("source")
    fmu = _inside(root, source, where, "source")
    if not fmu.is_file():
        raise SspError(f"{where}: its FMU '{source}' is not in the archive")
    try:
        md = read_model_description(str(fmu))
    except Exception as err:                                  # fmpy raises plain Exceptions
        raise SspError(f"{where}: '{source}' is not a readable FMU: {err}") from None
    impl = el.get("implementation", "any")
    interface = {"any": None, "CoSimulation": "cs", "ModelExchange": "me"}[impl]
    if interface == "cs" and md.coSimulation is None or interface == "me" and md.modelExchange is None:
        raise SspError(f"{where}: implementation '{impl}', but '{source}' has no such interface")
    variables = {v.name: v for v in md.modelVariables}
    units = _fmu_units(md)
    connectors = {}
    for c in el.findall("ssd:Connectors/ssd:Connector", NS):
        cname, ckind, cw = c.get("name"), c.get("kind"), _where(label, c)
        v = variables.get(cname)
        if v is None:
            raise SspError(f"{cw} of component '{name}': the FMU '{source}' has no variable '{cname}'")
        if ckind in ("input", "output") and v.causality != ckind:
            raise SspError(f"{cw} of component '{name}': kind '{ckind}', but the FMU's '{cname}' has causality "
                           f"'{v.causality}'")
        real = c.find("ssc:Real", NS)
        unit = real.get("unit") if real is not None else None
        if not _same_unit(unit, _unit_of(v), ssd_units, units):
            raise SspError(f"{cw} of component '{name}': unit '{unit}', the FMU's '{cname}' is in "
                           f"'{_unit_of(v)}': unit conversions are not done")
        connectors[cname] = {"kind": ckind, "unit": unit or _unit_of(v)}
    return {"name": name, "element": el, "fmu": fmu, "variables": variables, "units": units,
            "connectors": connectors, "interface": interface}


def _connections(system, comps, sys_conn, label, ssd_units) -> list[tuple[str, str]]:
    """(output "a.y", input "b.u") pairs between components. A connection from a component's output
    to an output connector of the system exposes it (nothing to run: left alone); an input connector
    of the system has no source inside a flat system and is refused."""
    pairs = []
    for el in system.findall("ssd:Connections/ssd:Connection", NS):
        where = _where(label, el)
        ends = []
        for side in ("start", "end"):
            e, cn = el.get(f"{side}Element") or None, el.get(f"{side}Connector")
            if e is None:
                if cn not in sys_conn:
                    raise SspError(f"{where}: the system has no connector '{cn}' ({side}Connector)")
                ends.append((None, cn, sys_conn[cn]))
                continue
            if e not in comps:
                raise SspError(f"{where}: no element '{e}' in the system ({side}Element)")
            c = comps[e]
            if cn not in c["connectors"]:
                hint = (f" (the FMU has a variable '{cn}': declare it in the component's ssd:Connectors)"
                        if cn in c["variables"] else "")
                raise SspError(f"{where}: component '{e}' has no connector '{cn}' ({side}Connector){hint}")
            ends.append((e, cn, c["connectors"][cn]["kind"]))
        transform = [etree.QName(t).localname for t in el if etree.QName(t).localname.endswith("Transformation")]
        if transform:
            raise SspError(f"{where}: a {transform[0]} on a connection is not supported (values pass unchanged)")
        (e1, c1, k1), (e2, c2, k2) = ends
        if {k1, k2} & {"parameter", "calculatedParameter", "inout"}:
            raise SspError(f"{where}: connects {k1} to {k2}: only output -> input connections are supported "
                           "(no parameter or inout connections)")
        if e1 is None or e2 is None:
            (sx, sk), (ce, cc, ck) = ((c1, k1), ends[1]) if e1 is None else ((c2, k2), ends[0])
            if e1 is None and e2 is None or ck != sk:
                raise SspError(f"{where}: connects the system's {sk} connector '{sx}' to "
                               + ("another connector of the system" if ce is None else f"the {ck} '{ce}.{cc}'")
                               + ": a system-to-component connection joins connectors of the same kind")
            if sk == "input":
                raise SspError(f"{where}: the system's input connector '{sx}' feeds '{ce}.{cc}', but nothing "
                               "drives it: the system must be closed (connect a component's output to the input)")
            continue                                          # an output exposed on the system
        if {k1, k2} != {"input", "output"}:
            raise SspError(f"{where}: connects {k1} '{e1}.{c1}' to {k2} '{e2}.{c2}': expected an output and an input")
        (src, sc), (dst, dc) = ((e1, c1), (e2, c2)) if k1 == "output" else ((e2, c2), (e1, c1))
        units = (comps[src]["connectors"][sc]["unit"], comps[dst]["connectors"][dc]["unit"])
        if el.get("suppressUnitConversion", "false") not in ("true", "1") and \
                not _same_unit(*units, ssd_units, comps[src]["units"], comps[dst]["units"]):
            raise SspError(f"{where}: '{src}.{sc}' is in '{units[0]}', '{dst}.{dc}' in '{units[1]}': unit "
                           "conversions are not done")
        pairs.append((f"{src}.{sc}", f"{dst}.{dc}"))
    return pairs


def _binding(b, root: Path, label: str, fmu: Path | None):
    """(name with the binding's prefix, (value, unit, units table, type), where) for each parameter."""
    where = _where(label, b)
    kind = b.get("type", SSV_TYPE)
    if kind != SSV_TYPE:
        raise SspError(f"{where}: type '{kind}': only SSP parameter sets ({SSV_TYPE}) are supported")
    if b.find("ssd:ParameterMapping", NS) is not None:
        raise SspError(f"{_where(label, b.find('ssd:ParameterMapping', NS))}: parameter mappings (.ssm) are not "
                       "supported: give the parameter set under the FMU's variable names")
    inline = b.find("ssd:ParameterValues", NS)
    source = b.get("source")
    if source and inline is not None:
        raise SspError(f"{where}: has both a source and inline ssd:ParameterValues")
    if source:
        if b.get("sourceBase", "SSD") == "component":
            if fmu is None:
                raise SspError(f"{where}: sourceBase='component' on the system")
            sets = [_ssv_in_fmu(fmu, source, where)]
        else:
            file = _inside(root, source, where, "source")
            if not file.is_file():
                raise SspError(f"{where}: its parameter set '{source}' is not in the archive")
            sets = [_parse(file, "SystemStructureParameterValues.xsd", f"{where}: {source}")]
        where = f"{where}: {source}"
    elif inline is not None:
        sets = inline.findall("ssv:ParameterSet", NS)
        for s in sets:
            _validate(s, "SystemStructureParameterValues.xsd", where)        # lxml validates a subtree in place
    else:
        sets = []
    prefix = b.get("prefix", "")
    for s in sets:
        units = _ssp_units(s.find("ssv:Units", NS))
        for p in s.findall("ssv:Parameters/ssv:Parameter", NS):
            v = next(iter(c for c in p if isinstance(c.tag, str) and c.tag.startswith(f"{{{NS['ssv']}}}")))
            yield prefix + p.get("name"), (v.get("value"), v.get("unit"), units, etree.QName(v).localname), \
                f"{where}: ssv:Parameter '{p.get('name')}' (line {p.sourceline})"


def _ssv_in_fmu(fmu: Path, source: str, where: str):
    with zipfile.ZipFile(fmu) as z:
        try:
            data = z.read(unquote(source))
        except KeyError:
            raise SspError(f"{where}: the FMU {fmu.name} holds no '{source}' (sourceBase='component')") from None
    root = etree.fromstring(data)
    _validate(root, "SystemStructureParameterValues.xsd", f"{where}: {source} in {fmu.name}")
    return root


def _assign(values, comps, comp: str, var: str, raw, where: str, ssd_units):
    """values[comp][var] = the parameter's value, checked against the FMU's variable."""
    c = comps[comp]
    text, unit, ssv_units, kind = raw
    v = c["variables"].get(var.split("[")[0] if var not in c["variables"] else var)
    if v is None:
        warnings.warn(f"{where}: component '{comp}' has no variable '{var}'; ignored (SSP 1.0: names that match "
                      "no variable are ignored)", SspWarning, stacklevel=3)
        return
    if v.causality not in ("parameter", "structuralParameter"):
        raise SspError(f"{where}: '{comp}.{var}' has causality '{v.causality}': this master sets parameters only "
                       "(no start values of inputs or states)")
    if kind in ("String", "Binary"):
        raise SspError(f"{where}: a {kind} value; only Real, Integer, Boolean and Enumeration parameters are "
                       "supported")
    if _SSP_TYPE.get(v.type) != kind:
        raise SspError(f"{where}: an ssv:{kind} value for '{comp}.{var}' (FMI type {v.type})")
    if kind == "Real":
        if not _same_unit(unit, _unit_of(v), ssv_units, ssd_units, c["units"]):
            raise SspError(f"{where}: value in '{unit}', '{comp}.{var}' is in '{_unit_of(v)}': unit "
                           "conversions are not done")
        value = float(text)
    elif kind == "Integer":
        value = int(text)
    elif kind == "Boolean":
        value = text in ("true", "1")
    else:                                                     # Enumeration: an item's name
        items = {i.name: int(i.value) for i in (getattr(v.declaredType, "items", None) or [])}
        if text not in items:
            raise SspError(f"{where}: enumeration item '{text}' is not one of {', '.join(items) or 'none'} "
                           f"of '{comp}.{var}'")
        value = items[text]
    values[comp][var] = (value, where)


def _experiment(doc, system, label, comps) -> dict:
    out = {}
    de = doc.find("ssd:DefaultExperiment", NS)
    if de is not None:
        for key, attr in (("start_time", "startTime"), ("stop_time", "stopTime")):
            if de.get(attr) is not None:
                out[key] = float(de.get(attr))
        for a in de.findall("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") == ANNOTATION:
                cs = a.find(f"{{{BG_NS}}}CoSimulation")
                if cs is None:
                    continue
                where = _where(label, a)
                if cs.get("stepSize") is not None:
                    out["step"] = float(cs.get("stepSize"))
                if cs.get("algorithm") is not None:
                    if cs.get("algorithm") not in ALGORITHMS:
                        raise SspError(f"{where}: algorithm '{cs.get('algorithm')}': expected one of "
                                       f"{', '.join(ALGORITHMS)}")
                    out["algorithm"] = cs.get("algorithm")
                if cs.get("order") is not None:
                    order = cs.get("order").split()
                    if sorted(order) != sorted(comps):
                        raise SspError(f"{where}: order '{cs.get('order')}' must name every component once "
                                       f"({', '.join(comps)})")
                    out["order"] = order
    if "step" not in out:                                     # OMSimulator's fixed-step master
        for a in system.findall("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") == OMS_TYPE:
                m = next(iter(a.iter(f"{{{OMS_NS}}}FixedStepMaster")), None)
                if m is not None and m.get("stepSize") is not None:
                    out["step"] = float(m.get("stepSize"))
    return out


# ---------------------------------------------------------------------------------------- write


def parameter_values(fmu: str | os.PathLike) -> dict[str, float | int | bool]:
    """The FMU's parameters (causality parameter) and their start values, as typed numbers."""
    from fmpy import read_model_description

    out = {}
    for v in read_model_description(str(fmu)).modelVariables:
        if v.causality == "parameter" and v.start is not None and _SSP_TYPE.get(v.type) in ("Real", "Integer",
                                                                                            "Boolean"):
            out[v.name] = _typed(v, v.start)
    return out


def _typed(v, x):
    t = _SSP_TYPE[v.type]
    if t == "Real":
        return float(x)
    if t == "Boolean":
        return x if isinstance(x, bool) else str(x).lower() in ("true", "1")
    return int(x)


def _text(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return repr(float(x))


def write_ssp(path: str | os.PathLike, slaves: Mapping[str, str | os.PathLike],
              connections: Sequence[Sequence[str]], parameters: Mapping[str, Mapping[str, object]] | None = None,
              default_experiment: Mapping[str, float] | None = None, *, algorithm: str | None = None,
              order: Sequence[str] | None = None, name: str = "system", description: str | None = None,
              interfaces: Mapping[str, str] | None = None) -> Path:
    """Write an SSP archive at `path`.

    slaves              component name -> FMU file (copied to resources/<name>.fmu)
    connections         ("a.y", "b.u") pairs: an output of one FMU to an input of another
    parameters          component name -> {variable: value}: the parameter set resources/<name>.ssv,
                        bound to the component (Real, Integer and Boolean parameters)
    default_experiment  {"start_time", "stop_time", "step"} (each optional): ssd:DefaultExperiment,
                        the step in the org.blindgrasp.cosimulation annotation (and OMSimulator's)
    algorithm, order    the master algorithm and stepping order (in the same annotation)
    interfaces          component name -> "cs" | "me": the component's implementation attribute
    Every component lists its inputs, outputs and parameters as ssd:Connectors (ssc:Real with the
    FMU's unit, ssc:Integer, ssc:Boolean, ...); the units used are defined in ssd:Units from the
    FMUs' BaseUnits. The SSD and the .ssv files are validated against the SSP 1.0 schemas.
    """
    from fmpy import read_model_description

    path, parameters, interfaces = Path(path), dict(parameters or {}), dict(interfaces or {})
    de = dict(default_experiment or {})
    unknown = set(parameters) - set(slaves) or set(interfaces) - set(slaves)
    if unknown:
        raise SspError(f"{path}: parameters/interfaces for '{sorted(unknown)[0]}', which is not a component")
    if algorithm is not None and algorithm not in ALGORITHMS:
        raise SspError(f"{path}: algorithm '{algorithm}': expected one of {', '.join(ALGORITHMS)}")
    if order is not None and sorted(order) != sorted(slaves):
        raise SspError(f"{path}: order {list(order)} must name every component once ({', '.join(slaves)})")
    mds, units = {}, {}
    for cname, fmu in slaves.items():
        if not cname or "." in cname:
            raise SspError(f"{path}: component name '{cname}': expected a non-empty name without '.'")
        if not Path(fmu).is_file():
            raise SspError(f"{path}: component '{cname}': no FMU at {fmu}")
        mds[cname] = read_model_description(str(fmu))
    nsmap = {k: NS[k] for k in ("ssd", "ssc", "ssv")}
    nsmap["bg"] = BG_NS
    nsmap["oms"] = OMS_NS
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=nsmap, version="1.0", name=name,
                         generationTool="blindgrasp")
    system = etree.SubElement(root, _q("ssd", "System"), name=name)
    if description:
        system.set("description", description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    variables = {}
    ssv_files = {}
    for cname, fmu in slaves.items():
        md = mds[cname]
        fmu_units = _fmu_units(md)
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=cname, type=FMU_TYPE,
                                source=f"resources/{cname}.fmu")
        if cname in interfaces:
            impl = {"cs": "CoSimulation", "me": "ModelExchange"}.get(interfaces[cname])
            if impl is None:
                raise SspError(f"{path}: component '{cname}': interface '{interfaces[cname]}': expected 'cs' or 'me'")
            comp.set("implementation", impl)
        conns = etree.SubElement(comp, _q("ssd", "Connectors"))
        variables[cname] = {v.name: v for v in md.modelVariables}
        for v in md.modelVariables:
            kind, t = _KIND.get(v.causality), _SSP_TYPE.get(v.type)
            if kind is None or t is None:
                continue
            c = etree.SubElement(conns, _q("ssd", "Connector"), name=v.name, kind=kind)
            if v.description:
                c.set("description", v.description)
            _type_element(c, t, v, fmu_units, units)
        if len(conns) == 0:
            comp.remove(conns)
        given = parameters.get(cname)
        if given:
            ssv_files[cname] = _parameter_set(path, cname, given, variables[cname], fmu_units)
            binds = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            etree.SubElement(binds, _q("ssd", "ParameterBinding"), source=f"resources/{cname}.ssv")
    if connections:
        box = etree.SubElement(system, _q("ssd", "Connections"))
        for pair in connections:
            a, b = (str(e) for e in pair)
            (sa, va), (sb, vb) = (_split(path, a, variables), _split(path, b, variables))
            for s, var, want in ((sa, va, "output"), (sb, vb, "input")):
                if variables[s][var].causality != want:
                    raise SspError(f"{path}: connection {a} -> {b}: '{s}.{var}' has causality "
                                   f"'{variables[s][var].causality}', expected {want}")
            etree.SubElement(box, _q("ssd", "Connection"), startElement=sa, startConnector=va, endElement=sb,
                             endConnector=vb)
    step = de.get("step")
    if step is not None:
        ann = etree.SubElement(etree.SubElement(system, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                               type=OMS_TYPE)
        info = etree.SubElement(etree.SubElement(ann, f"{{{OMS_NS}}}Annotations"), f"{{{OMS_NS}}}SimulationInformation")
        etree.SubElement(info, f"{{{OMS_NS}}}FixedStepMaster", description="oms-ma", stepSize=_text(float(step)))
    if units:
        _units_element(root, units, "ssd")
    ex = etree.SubElement(root, _q("ssd", "DefaultExperiment"))
    for key, attr in (("start_time", "startTime"), ("stop_time", "stopTime")):
        if de.get(key) is not None:
            ex.set(attr, _text(float(de[key])))
    if step is not None or algorithm or order:
        ann = etree.SubElement(etree.SubElement(ex, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                               type=ANNOTATION)
        cs = etree.SubElement(ann, f"{{{BG_NS}}}CoSimulation")
        if step is not None:
            cs.set("stepSize", _text(float(step)))
        if algorithm:
            cs.set("algorithm", algorithm)
        if order:
            cs.set("order", " ".join(order))
    _validate(root, "SystemStructureDescription.xsd", f"{path}: {SSD} as written")
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:     # complete or absent
        z.writestr(SSD, etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))
        for cname, fmu in slaves.items():
            z.write(fmu, f"resources/{cname}.fmu")
        for cname, doc in ssv_files.items():
            z.writestr(f"resources/{cname}.ssv", etree.tostring(doc, xml_declaration=True, encoding="UTF-8",
                                                                pretty_print=True))
    return path


def _split(path, full: str, variables) -> tuple[str, str]:
    s, dot, var = full.partition(".")
    if not dot or s not in variables:
        raise SspError(f"{path}: connection end '{full}': expected component.variable with a component of "
                       f"{', '.join(variables)}")
    if var not in variables[s]:
        raise SspError(f"{path}: connection end '{full}': component '{s}' has no variable '{var}'")
    return s, var


def _unit_key(unit: str, fmu_units) -> tuple | None:
    if unit in fmu_units:
        return fmu_units[unit]
    from blindgrasp.fmu.units import base_unit
    b = base_unit(unit)
    return None if b is None else (b[0], 0.0, tuple(b[1].get(k, 0) for k in BASE))


def _set_unit(el, v, fmu_units, units):
    """The variable's unit on `el` (and in `units`, name -> base unit) where its base unit is known
    and agrees with the one of that name already in `units`."""
    unit = _unit_of(v)
    key = _unit_key(unit, fmu_units) if unit else None
    if key is not None and units.setdefault(unit, key) == key:
        el.set("unit", unit)


def _type_element(parent, t: str, v, fmu_units, units):
    """ssc:Real (with the unit, defined in `units`), ssc:Integer, ... under a connector."""
    el = etree.SubElement(parent, _q("ssc", t))
    if t == "Real":
        _set_unit(el, v, fmu_units, units)
    elif t == "Enumeration":
        dt = getattr(v, "declaredType", None)
        el.set("name", getattr(dt, "name", None) or v.name)
    return el


def _units_element(parent, units, prefix: str):
    """<prefix>:Units with one ssc:Unit (its BaseUnit) per unit used."""
    box = etree.SubElement(parent, _q(prefix, "Units"))
    for uname, (factor, offset, exps) in units.items():
        u = etree.SubElement(box, _q("ssc", "Unit"), name=uname)
        b = etree.SubElement(u, _q("ssc", "BaseUnit"))
        for k, e in zip(BASE, exps):
            if e:
                b.set(k, str(e))
        if factor != 1.0:
            b.set("factor", _text(factor))
        if offset != 0.0:
            b.set("offset", _text(offset))


def _parameter_set(path, cname, given, variables, fmu_units):
    """The ssv:ParameterSet of one component's parameter values."""
    doc = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]}, version="1.0",
                        name=cname, generationTool="blindgrasp")
    box = etree.SubElement(doc, _q("ssv", "Parameters"))
    units = {}
    for var, value in given.items():
        v = variables.get(var)
        if v is None or v.causality not in ("parameter", "structuralParameter"):
            raise SspError(f"{path}: component '{cname}': '{var}' is not a parameter of its FMU")
        t = _SSP_TYPE.get(v.type)
        if t not in ("Real", "Integer", "Boolean"):
            raise SspError(f"{path}: component '{cname}': parameter '{var}' has the FMI type {v.type}; Real, "
                           "Integer and Boolean parameters are written")
        p = etree.SubElement(box, _q("ssv", "Parameter"), name=var)
        el = etree.SubElement(p, _q("ssv", t), value=_text(_typed(v, value)))
        if t == "Real":
            _set_unit(el, v, fmu_units, units)
    if units:
        _units_element(doc, units, "ssv")
    _validate(doc, "SystemStructureParameterValues.xsd", f"{path}: resources/{cname}.ssv as written")
    return doc
