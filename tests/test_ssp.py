"""SSP 1.0 archives (cosim/ssp.py, blindgrasp/ssp_export.py, `blindgrasp export-ssp`).

* the exported grasp: its SSD and parameter sets validate against the SSP 1.0 XSDs (fmpy's copies),
  fmpy's own SSP reader reads its components, connections and parameter values as written, and
  read_ssp gives back what write_ssp was given;
* run in our master, the exported grasp equals the scenario co-simulated with the same plant FMU
  (a {fmu: path} slave) at the same step to roundoff (0 measured); against the IDAS plant slave
  (`blindgrasp cosim`'s default) it differs by the plant FMU's own integration error, second order
  in its inner step;
* a hand-written SSP of two tiny FMUs (tests/tiny_fmus.py) with three kinds of parameter binding
  runs to the analytic two-mass oscillator of the parameters it sets;
* SSPs this master cannot run give errors naming the SSD element.
"""
from __future__ import annotations

import copy
import math
import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from blindgrasp.cosim import ALGORITHMS, controller_connections, fmu_slave
from blindgrasp.cosim.ssp import SspError, SspWarning, parameter_values, read_ssp, schema, write_ssp
from blindgrasp.scenario import Scenario
from blindgrasp.system_file import system_from_mapping
from tiny_fmus import build
from cli_inprocess import blindgrasp

HORIZON = 0.1
OVERRIDES = [f"simulation.stop_time={HORIZON}", "components.tip1.k=2.5e5", "components.controller.f_d=1.2"]


def run_mapping(m: dict, **kw):
    """The mapping read_ssp returns, run in our master with the monolithic column names (tip1.f, not
    plant.tip1.f as a system file records them), to set against the scenario's co-simulation."""
    slaves = [fmu_slave(s["fmu"], n, s.get("interface"), parameters=s["parameters"]) for n, s in m["slaves"].items()]
    master = ALGORITHMS[m.get("algorithm", "gauss-seidel")](slaves, [tuple(c) for c in m["connections"]],
                                                            m.get("step"), t0=m.get("start_time"),
                                                            order=m.get("order"), **kw)
    return master.run(m.get("stop_time"))


# ------------------------------------------------------------------------------ the exported grasp


@pytest.fixture(scope="module")
def grasp(tmp_path_factory, scenario_dir):
    """`blindgrasp export-ssp` of paper_2d over 0.1 s with two parameters changed, read back."""
    d = tmp_path_factory.mktemp("ssp_grasp")
    path = d / "grasp.ssp"
    args = ["export-ssp", scenario_dir / "paper_2d.yaml", "-o", path]
    for o in OVERRIDES:
        args += ["--set", o]
    p = blindgrasp(*args)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"wrote {path}"
    scenario = Scenario.load(scenario_dir / "paper_2d.yaml", OVERRIDES)
    return scenario, path, read_ssp(path, d / "work")


def test_exported_ssd_and_parameter_sets_validate_against_the_ssp_xsds(grasp):
    _, path, _ = grasp
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert names == {"SystemStructure.ssd", "resources/plant.fmu", "resources/controller.fmu",
                         "resources/plant.ssv", "resources/controller.ssv"}
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        xsd = schema()
        assert xsd.validate(ssd), xsd.error_log
        for n in ("plant", "controller"):
            ssv = etree.fromstring(z.read(f"resources/{n}.ssv"))
            assert schema("SystemStructureParameterValues.xsd").validate(ssv)
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    u = ssd.find(".//ssd:Component[@name='plant']/ssd:Connectors/ssd:Connector[@name='finger1.u[1]']", ns)
    assert u.get("kind") == "input" and u.find("ssc:Real", ns).get("unit") == "N.m"
    q = ssd.find(".//ssd:Component[@name='controller']/ssd:Connectors/ssd:Connector[@name='finger1.qd[1]']", ns)
    assert q.get("kind") == "input" and q.find("ssc:Real", ns).get("unit") == "rad/s"
    nm = ssd.find("ssd:Units/ssc:Unit[@name='N.m']/ssc:BaseUnit", ns)
    assert (nm.get("kg"), nm.get("m"), nm.get("s")) == ("1", "2", "-2")
    de = ssd.find("ssd:DefaultExperiment", ns)
    assert (float(de.get("startTime")), float(de.get("stopTime"))) == (0.0, HORIZON)


def test_fmpy_reads_the_exported_ssp_as_written(grasp):
    """fmpy's SSP reader (which validates the SSD and each .ssv): the two components, every
    connection, and the scenario's parameter values (the overridden tip1.k and f_d among them)."""
    scenario, path, _ = grasp
    ssd = read_ssd(str(path))
    comps = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in comps.items()} == {"plant": "resources/plant.fmu",
                                                       "controller": "resources/controller.fmu"}
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    want = controller_connections(scenario.problem().build(), "plant", "controller")
    assert got == {tuple(a.split(".", 1)) + tuple(b.split(".", 1)) for a, b in want} and len(got) == 15
    values = {n: {p.name: float(p.value) for b in c.parameterBindings for s in b.parameterValues for p in s.parameters}
              for n, c in comps.items()}
    assert values["plant"]["tip1.k"] == 2.5e5 and values["plant"]["tip2.k"] == 3.0e5
    assert values["controller"]["f_d"] == 1.2 and values["plant"]["object.theta0"] == -15 * math.pi / 180
    assert {k: values["plant"][k] for k in ("object.M", "finger1.lengths[2]")} == {"object.M": 0.04,
                                                                                  "finger1.lengths[2]": 0.039}


def test_read_ssp_gives_back_what_write_ssp_was_given(grasp, tmp_path):
    """read_ssp(write_ssp(...)): FMUs byte for byte, connections, parameter values (as doubles, exactly),
    start, stop, step, algorithm, order; and once more through write_ssp of what was read."""
    scenario, path, m = grasp
    assert set(m) == {"slaves", "connections", "start_time", "stop_time", "step", "algorithm", "order"}
    assert (m["start_time"], m["stop_time"], m["step"]) == (0.0, HORIZON, scenario.model.cosimulation.step)
    assert (m["algorithm"], m["order"]) == ("gauss-seidel", ["plant", "controller"])
    assert m["connections"] == [list(c) for c in controller_connections(scenario.problem().build(), "plant",
                                                                        "controller")]
    for name, spec in m["slaves"].items():
        assert spec["parameters"] == parameter_values(spec["fmu"]) and len(spec["parameters"]) > 10
    again = write_ssp(tmp_path / "again.ssp", {n: s["fmu"] for n, s in m["slaves"].items()}, m["connections"],
                      {n: s["parameters"] for n, s in m["slaves"].items()},
                      {k: m[k] for k in ("start_time", "stop_time", "step")}, algorithm="jacobi",
                      order=["controller", "plant"], interfaces={"plant": "cs"})
    m2 = read_ssp(again, tmp_path / "work")
    assert m2["slaves"]["plant"]["interface"] == "cs" and "interface" not in m2["slaves"]["controller"]
    assert (m2["algorithm"], m2["order"]) == ("jacobi", ["controller", "plant"])
    for key in ("connections", "start_time", "stop_time", "step"):
        assert m2[key] == m[key]
    for name in m["slaves"]:
        assert m2["slaves"][name]["parameters"] == m["slaves"][name]["parameters"]
        with open(m2["slaves"][name]["fmu"], "rb") as a, open(m["slaves"][name]["fmu"], "rb") as b:
            assert a.read() == b.read()


def _same_plant_fmu_scenario(scenario, m):
    """The scenario with its cosimulation slaves: the SSP's plant FMU by path, the controller exported."""
    data = copy.deepcopy(scenario.data)
    data["cosimulation"] = {"slaves": {"plant": {"fmu": m["slaves"]["plant"]["fmu"]},
                                       "controller": {"from": "controller"}},
                            "connections": m["connections"], "step": m["step"]}
    return Scenario.from_dict(data, scenario.source)


def test_exported_grasp_runs_as_the_scenario_with_the_same_plant_fmu(grasp):
    """The SSP run in our master, and `blindgrasp cosim`'s set-up of the scenario with the SSP's plant
    FMU as a {fmu: path} slave: the same FMUs, parameters, connections and step, so the same
    numbers (every recorded column; bound 1e-12, measured 0)."""
    from blindgrasp.cosim_report import setup

    scenario, _, m = grasp
    mine = run_mapping(m)
    ref = setup(_same_plant_fmu_scenario(scenario, m)).master.run(HORIZON)
    assert mine.ok and ref.ok and mine.stats["steps"] == round(HORIZON / m["step"])
    np.testing.assert_array_equal(mine.time, ref.time)
    assert set(mine.columns) == set(ref.columns) and len(mine.columns) > 20
    worst = max(np.abs(np.asarray(mine[c]) - np.asarray(ref[c])).max() for c in mine.columns)
    assert worst <= 1e-12, worst
    # the grasp is there (the tips press after t = 0, where they just touch), and the parameter set
    # counts: the SSP's f_d = 1.2 N (the scenario's override) put back to 1.0 changes the torques
    assert min(mine["tip1.f"][1:].min(), mine["tip2.f"][1:].min()) > 0
    other = copy.deepcopy(m)
    assert other["slaves"]["controller"]["parameters"]["f_d"] == 1.2
    other["slaves"]["controller"]["parameters"]["f_d"] = 1.0
    assert np.abs(run_mapping(other)["finger1.u[1]"] - mine["finger1.u[1]"]).max() > 1e-4


def test_cosim_of_the_ssp_file_is_the_ssp_run_and_show_lists_it(grasp, tmp_path, capsys):
    """`blindgrasp cosim grasp.ssp -o DIR` (an SSP runs as a system file does) writes the same
    numbers as the SSP's mapping run through the API (and as run_mapping: the same master), with no
    grasp verdict; show lists its slaves."""
    import json

    from blindgrasp.cli import main
    from blindgrasp.results import read_table

    _, path, m = grasp
    assert main(["cosim", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    table = read_table(tmp_path / "out" / "results.csv")
    api = system_from_mapping(m, tmp_path, "<ssp>").run()
    assert len(api.columns) > 20 and api.stats["steps"] == round(HORIZON / m["step"])
    np.testing.assert_array_equal(table["time"], api.time)
    for c in api.columns:
        np.testing.assert_array_equal(table[c], api[c])
    np.testing.assert_array_equal(api["plant.tip1.f"], run_mapping(m)["tip1.f"])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "completed" and "outcome" not in summary
    capsys.readouterr()
    assert main(["show", str(path)]) == 0
    shown = capsys.readouterr().out
    assert "plant:" in shown and "controller:" in shown and "tip1.f" in shown


def test_exported_ssp_equals_cosim_of_the_scenario_with_its_plant_fmu(grasp, tmp_path):
    """`blindgrasp cosim scenarios/paper_2d.yaml --plant fmu` (the plant as the CS FMU export-ssp packs)
    at the SSP's step: results.csv on its output grid equals the SSP run at those times (bound 1e-12:
    the CSV's 15 significant digits; the same FMUs, parameters and step compute the same numbers)."""
    from blindgrasp.cli import main
    from blindgrasp.results import read_table

    scenario, _, m = grasp
    argv = ["cosim", scenario.source, "--plant", "fmu", "-o", str(tmp_path / "out"), "-q"]
    for o in OVERRIDES:
        argv += ["--set", o]
    assert main(argv) in (0, 1)            # completed: settled or not over the short horizon
    table = read_table(tmp_path / "out" / "results.csv")
    mine = run_mapping(m)
    rows = np.searchsorted(mine.time, table["time"])
    np.testing.assert_allclose(mine.time[rows], table["time"], rtol=0, atol=1e-12)
    shared = [c for c in mine.columns if c in table and c != "time"]
    assert len(shared) > 20 and "object.theta" in shared and "finger1.u[1]" in shared
    for c in shared:
        np.testing.assert_allclose(table[c], np.asarray(mine[c])[rows], rtol=1e-12, atol=1e-12, err_msg=c)


def test_against_the_idas_plant_the_gap_is_the_plant_fmus_integration_error(grasp):
    """`blindgrasp cosim`'s default plant is the IDAS slave (reltol 1e-10); the SSP's is the CS plant FMU
    (SDIRK2 in equal inner steps: h / ceil(h / inner_step), h/3 at the default 1e-4 s). At the same step
    the joint angles differ by the FMU's integration error: second order in its inner step (h/6
    divides the gap by 4; bounds 3.5-4.5), below 5e-6 rad at h/3 (docs/plant-fmu.md: 6.2e-6 rad open
    loop over 0.05 s at 1e-4 s)."""
    from blindgrasp.cosim_report import setup

    scenario, _, m = grasp
    idas = setup(scenario).master.run(HORIZON)
    angles = [c for c in idas.columns if ".q[" in c or c == "object.theta"]

    def gap(mapping):
        r = run_mapping(mapping)
        return max(np.abs(np.asarray(r[c]) - np.asarray(idas[c])).max() for c in angles)

    fine = copy.deepcopy(m)                    # the plant's inner step is a parameter of its set (.ssv)
    assert fine["slaves"]["plant"]["parameters"]["inner_step"] == 1e-4
    h = m["step"]
    assert math.ceil(h / 1e-4) == 3
    fine["slaves"]["plant"]["parameters"]["inner_step"] = h / 6 * (1 + 1e-9)
    coarse_gap, fine_gap = gap(m), gap(fine)
    assert 1e-9 < coarse_gap < 5e-6, coarse_gap
    assert 3.5 < coarse_gap / fine_gap < 4.5, (coarse_gap, fine_gap)


def test_fmi3_export_validates_and_runs_the_fmi2_trajectory(grasp, tmp_path):
    """--fmi 3: both FMUs FMI 3.0 (the plant's `time` is no connector). The states are the FMI 2
    SSP's to 1e-12; the rolling forces tipK.lambda, which depend directly on the torques, are
    recorded before the torques of t_k+1 arrive (FMI 3 forbids a get after a set without a doStep:
    cosim/master.py), so only those columns differ."""
    from blindgrasp.ssp_export import export_ssp

    scenario, _, m2 = grasp
    path = export_ssp(scenario, tmp_path / "grasp3.ssp", 3)
    with zipfile.ZipFile(path) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
    assert schema().validate(ssd)
    assert {c.name for c in read_ssd(str(path)).system.elements} == {"plant", "controller"}
    m3 = read_ssp(path, tmp_path / "work")
    assert m3["connections"] == m2["connections"]
    r2, r3 = run_mapping(m2), run_mapping(m3)
    assert r3.ok and set(r3.columns) == set(r2.columns)
    for c in r2.columns:
        if not c.endswith(".lambda"):
            assert np.abs(np.asarray(r3[c]) - np.asarray(r2[c])).max() <= 1e-12, c


# ----------------------------------------------------------------------- a hand-written SSP


SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="oscillator"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:bg="urn:blindgrasp:ssp:cosimulation:1">
"""

def _inline(name: str, prefix: str = "", **values) -> str:
    """An ssd:ParameterBinding with an inline ssv:ParameterSet of Real values."""
    head = f'<ssd:ParameterBinding prefix="{prefix}">' if prefix else "<ssd:ParameterBinding>"
    params = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v}"/></ssv:Parameter>' for k, v in values.items())
    return (f'{head}<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="{name}"><ssv:Parameters>{params}'
            "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>")


# two masses (k = 2 each, set by an .ssv and inline) and a coupling spring kc = 1 (set on the system,
# overriding the component's inline kc = 7); m1.k first given 5, then 2 by a later binding
SYSTEM = f"""  <ssd:System name="oscillator">
    <ssd:Connectors>
      <ssd:Connector name="x1_out" kind="output"><ssc:Real/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>{_inline("coupling", "m2.", kc="1.0")}</ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="m1" source="resources/mass.fmu" implementation="CoSimulation">
        <ssd:Connectors>
          <ssd:Connector name="x" kind="output"><ssc:Real M1X_UNIT/></ssd:Connector>
          <ssd:Connector name="F" kind="input"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          {_inline("first", k="5")}
          <ssd:ParameterBinding source="resources/m1.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="m2" source="resources/coupler.fmu">
        <ssd:Connectors>
          <ssd:Connector name="x1" kind="input"><ssc:Real M2X1_UNIT/></ssd:Connector>
          <ssd:Connector name="F" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>{_inline("m2", k="2.0", kc="7.0")}</ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="m1" startConnector="x" endElement="m2" endConnector="x1"/>
      <ssd:Connection startElement="m1" startConnector="F" endElement="m2" endConnector="F"/>
      <ssd:Connection startElement="m1" startConnector="x" endConnector="x1_out"/>
    </ssd:Connections>
  </ssd:System>
"""
UNITS = """  <ssd:Units>
    <ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>
    <ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit>
  </ssd:Units>
"""
TAIL = """  <ssd:DefaultExperiment startTime="0" stopTime="2">
    <ssd:Annotations>
      <ssc:Annotation type="org.blindgrasp.cosimulation">
        <bg:CoSimulation stepSize="0.001" order="m1 m2"/>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="m1" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="k"><ssv:Real value="2.0"/></ssv:Parameter>
    <ssv:Parameter name="PARAM"><ssv:Real value="1.0"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp_tiny")
    return {"mass": build(d, "mass", 2), "coupler": build(d, "coupler", 2)}


def _ssp(path, tiny, ssd=None, replace=(), ssv=SSV, units="", skip=(), param="m"):
    """The hand-written SSP at path, its SSD text changed by `replace` ((old, new) pairs), `skip`
    archive members left out."""
    text = SSD_HEAD + SYSTEM + units + TAIL if ssd is None else ssd
    for old, new in replace:
        assert old in text, old
        text = text.replace(old, new)
    text = text.replace("M1X_UNIT", "").replace("M2X1_UNIT", "")
    files = {"SystemStructure.ssd": text, "resources/m1.ssv": ssv.replace("PARAM", param)}
    with zipfile.ZipFile(path, "w") as z:
        for name, data in files.items():
            if name not in skip:
                z.writestr(name, data)
        for name, fmu in (("resources/mass.fmu", tiny["mass"]), ("resources/coupler.fmu", tiny["coupler"])):
            if name not in skip:
                z.write(fmu, name)
    return path


def test_hand_written_ssp_runs_with_its_parameters(tiny, tmp_path):
    """m x'' = -k x - kc (x - x_other) for two unit masses with k = 2, kc = 1 from three kinds of binding:
    modes sqrt(k) and sqrt(k + 2 kc) = 2. The analytic solution from x1(0) = 1 is met to the
    coupling's first-order error (h = 1e-3 over 2 s: < 2e-3; the files' defaults k = 1, kc = 0.5
    miss it by > 0.3). fmpy reads the same archive."""
    path = _ssp(tmp_path / "osc.ssp", tiny)
    m = read_ssp(path, tmp_path / "work")
    assert m["slaves"]["m1"]["parameters"] == {"k": 2.0, "m": 1.0}
    assert m["slaves"]["m2"]["parameters"] == {"k": 2.0, "kc": 1.0}
    assert m["slaves"]["m1"]["interface"] == "cs" and "interface" not in m["slaves"]["m2"]
    assert m["connections"] == [["m1.x", "m2.x1"], ["m2.F", "m1.F"]]
    assert (m["start_time"], m["stop_time"], m["step"], m["order"]) == (0.0, 2.0, 1e-3, ["m1", "m2"])
    r = run_mapping(m)
    assert r.ok, r.message
    w1, w2 = math.sqrt(2.0), 2.0
    t = r.time
    x1, x2 = (np.cos(w1 * t) + np.cos(w2 * t)) / 2, (np.cos(w1 * t) - np.cos(w2 * t)) / 2
    err = max(np.abs(r["x"] - x1).max(), np.abs(r["x2"] - x2).max())
    assert err < 2e-3, err
    defaults = np.cos(t) / 2 + np.cos(math.sqrt(2.0) * t) / 2
    assert np.abs(r["x"] - defaults).max() > 0.3
    assert {c.name for c in read_ssd(str(path)).system.elements} == {"m1", "m2"}


def test_names_the_fmu_lacks_are_ignored_with_a_warning(tiny, tmp_path):
    path = _ssp(tmp_path / "osc.ssp", tiny, param="damping")
    with pytest.warns(SspWarning, match=r"resources/m1\.ssv: ssv:Parameter 'damping' .*component 'm1' has no "
                                        r"variable 'damping'; ignored"):
        m = read_ssp(path, tmp_path / "work")
    assert m["slaves"]["m1"]["parameters"] == {"k": 2.0}


@pytest.mark.parametrize("change, message", [
    ({"skip": ["resources/coupler.fmu"]}, r"ssd:Component 'm2' \(line \d+\): its FMU 'resources/coupler\.fmu' is "
                                          r"not in the archive"),
    ({"skip": ["SystemStructure.ssd"]}, r"osc\.ssp: no SystemStructure\.ssd at the archive's root"),
    ({"skip": ["resources/m1.ssv"]}, r"ssd:ParameterBinding \(line \d+\): its parameter set 'resources/m1\.ssv' "
                                     r"is not in the archive"),
    ({"replace": [('endConnector="x1"/>', 'endConnector="x9"/>')]},
     r"ssd:Connection \(line \d+\): component 'm2' has no connector 'x9' \(endConnector\)"),
    ({"replace": [('<ssd:Connector name="F" kind="input"><ssc:Real/></ssd:Connector>', "")]},
     r"component 'm1' has no connector 'F' \(startConnector\) \(the FMU has a variable 'F': declare it"),
    ({"replace": [('startElement="m1" startConnector="x" endElement="m2"', 'startElement="m3" startConnector="x" '
                                                                           'endElement="m2"')]},
     r"ssd:Connection \(line \d+\): no element 'm3' in the system \(startElement\)"),
    ({"replace": [('<ssd:Connector name="x" kind="output">', '<ssd:Connector name="xx" kind="output">')]},
     r"ssd:Connector 'xx' \(line \d+\) of component 'm1': the FMU 'resources/mass\.fmu' has no variable 'xx'"),
    ({"replace": [('endElement="m2" endConnector="x1"/>', 'endElement="m2" endConnector="x1">'
                   '<ssc:LinearTransformation factor="1000"/></ssd:Connection>')]},
     r"ssd:Connection \(line \d+\): a LinearTransformation on a connection is not supported"),
    ({"units": UNITS, "replace": [("M1X_UNIT", "unit=\"m\""), ("M2X1_UNIT", "unit=\"mm\"")]}, None),
    ({"replace": [('<ssd:ParameterBinding source="resources/m1.ssv"/>',
                   '<ssd:ParameterBinding source="resources/m1.ssv"><ssd:ParameterMapping source="resources/m1.ssm"/>'
                   '</ssd:ParameterBinding>')]},
     r"ssd:ParameterMapping \(line \d+\): parameter mappings \(\.ssm\) are not supported"),
    ({"replace": [('<ssd:Connector name="x1_out" kind="output"><ssc:Real/></ssd:Connector>',
                   '<ssd:Connector name="x1_out" kind="input"><ssc:Real/></ssd:Connector>'),
                  ('startConnector="x" endConnector="x1_out"', 'startConnector="F" endConnector="x1_out"')]},
     r"the system's input connector 'x1_out' feeds 'm1\.F', but nothing drives it"),
    ({"replace": [('<ssv:Parameter name="kc"><ssv:Real value="1.0"/>',
                   '<ssv:Parameter name="F"><ssv:Real value="1.0"/>'),
                  ('prefix="m2."', 'prefix="m1."')]},
     r"'m1\.F' has causality 'input': this master sets parameters only"),
    ({"replace": [('<ssd:Component name="m2" source', '<ssd:Component source')]},
     r"not valid against the SSP 1\.0 schema SystemStructureDescription\.xsd: line \d+: .*'name' is required"),
    ({"replace": [('</ssd:Connections>', '</ssd:Connection>')]}, r"SystemStructure\.ssd: not well-formed XML"),
])
def test_ssps_this_master_cannot_run_are_refused_naming_the_element(tiny, tmp_path, change, message):
    if message is None:     # a connector in mm on the FMU's x1 in m: a conversion the master does not do
        message = (r"ssd:Connector 'x1' \(line \d+\) of component 'm2': unit 'mm', the FMU's 'x1' is in 'm': unit "
                   r"conversions are not done")
    path = _ssp(tmp_path / "osc.ssp", tiny, **change)
    with pytest.raises(SspError, match=message):
        read_ssp(path, tmp_path / "work")


def test_same_units_by_another_name_pass(tiny, tmp_path):
    """m and a unit 'metre' with the same BaseUnit: no conversion needed, the SSP runs."""
    units = UNITS.replace('<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/>',
                          '<ssc:Unit name="metre"><ssc:BaseUnit m="1"/>')
    path = _ssp(tmp_path / "osc.ssp", tiny, units=units,
                replace=[("M1X_UNIT", "unit=\"m\""), ("M2X1_UNIT", "unit=\"metre\"")])
    assert read_ssp(path, tmp_path / "work")["connections"][0] == ["m1.x", "m2.x1"]


def test_not_an_archive_and_bad_writes(tiny, tmp_path):
    junk = tmp_path / "junk.ssp"
    junk.write_text("not a zip")
    with pytest.raises(SspError, match=r"junk\.ssp: not an SSP archive"):
        read_ssp(junk, tmp_path)
    with pytest.raises(SspError, match=r"connection m2\.x1 -> m1\.F: 'm2\.x1' has causality 'input', expected output"):
        write_ssp(tmp_path / "w.ssp", {"m1": tiny["mass"], "m2": tiny["coupler"]}, [("m2.x1", "m1.F")])
    with pytest.raises(SspError, match=r"component 'm1': 'x' is not a parameter of its FMU"):
        write_ssp(tmp_path / "w.ssp", {"m1": tiny["mass"], "m2": tiny["coupler"]}, [], {"m1": {"x": 1.0}})
    with pytest.raises(SspError, match=r"connection end 'm3\.x'"):
        write_ssp(tmp_path / "w.ssp", {"m1": tiny["mass"]}, [("m3.x", "m1.F")])
    assert not (tmp_path / "w.ssp").exists()


def test_omsimulator_step_annotation_and_a_parameter_set_inside_the_fmu(tiny, tmp_path):
    """Without our annotation the step is OMSimulator's FixedStepMaster stepSize; a binding with
    sourceBase="component" reads its .ssv from inside the FMU."""
    inside = tmp_path / "mass.fmu"
    inside.write_bytes(tiny["mass"].read_bytes())
    with zipfile.ZipFile(inside, "a") as z:
        z.writestr("resources/set.ssv", SSV.replace("2.0", "3.0").replace("PARAM", "m"))
    oms = ('<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations xmlns:oms="https://raw.'
           'githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"><oms:SimulationInformation>'
           '<oms:FixedStepMaster description="oms-ma" stepSize="0.002"/></oms:SimulationInformation>'
           '</oms:Annotations></ssc:Annotation></ssd:Annotations>\n  </ssd:System>')
    ssd = (SSD_HEAD + SYSTEM + TAIL).replace("  </ssd:System>", "    " + oms, 1)
    ssd = ssd.replace('<ssd:ParameterBinding source="resources/m1.ssv"/>',
                      '<ssd:ParameterBinding source="resources/set.ssv" sourceBase="component"/>')
    ours = ssd.index('    <ssd:Annotations>\n      <ssc:Annotation type="org.blindgrasp')
    ssd = ssd[:ours] + ssd[ssd.index("  </ssd:DefaultExperiment>"):]
    path = _ssp(tmp_path / "oms.ssp", {**tiny, "mass": inside}, ssd=ssd)
    m = read_ssp(path, tmp_path / "work")
    assert m["step"] == 0.002 and "order" not in m
    assert m["slaves"]["m1"]["parameters"] == {"k": 3.0, "m": 1.0}
    assert run_mapping(m).ok


def test_export_ssp_refuses_a_directory_and_a_bad_step(tmp_path, scenario_dir):
    for extra, fragment in (([], "is a directory; expected the path of the file to write"),
                            (["--step", "0"], "--step 0.0: expected a communication step > 0 [s]")):
        out = tmp_path if not extra else tmp_path / "g.ssp"
        p = blindgrasp("export-ssp", scenario_dir / "paper_2d.yaml", "-o", out, *extra)
        assert p.returncode == 2 and fragment in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not (tmp_path / "g.ssp").exists()


TYPED = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="typed" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="typed"/>
  <UnitDefinitions><Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit></UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="1"/><Item name="fast" value="2"/></Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="n" valueReference="1" causality="parameter" variability="fixed"><Integer start="3"/>
    </ScalarVariable>
    <ScalarVariable name="on" valueReference="2" causality="parameter" variability="fixed"><Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="3" causality="parameter" variability="fixed">
      <Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="angle" valueReference="4" causality="parameter" variability="fixed">
      <Real unit="deg" start="10"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


def test_integer_boolean_enumeration_and_unit_checked_parameters(tmp_path):
    """Parameter sets keep Integer and Boolean values typed (write and read); an ssv:Enumeration is the
    item's name; a Real in another unit than the variable's is refused (no conversion)."""
    fmu = tmp_path / "typed.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", TYPED)
    path = write_ssp(tmp_path / "typed.ssp", {"t": fmu}, [], {"t": {"n": 7, "on": True, "angle": 12.5}})
    with zipfile.ZipFile(path) as z:
        ssv = z.read("resources/t.ssv").decode()
    assert '<ssv:Integer value="7"/>' in ssv and '<ssv:Boolean value="true"/>' in ssv
    assert '<ssv:Real value="12.5" unit="deg"/>' in ssv and 'name="deg"' in ssv
    assert read_ssp(path, tmp_path / "w")["slaves"]["t"]["parameters"] == {"n": 7, "on": True, "angle": 12.5}
    with pytest.raises(SspError, match=r"parameter 'mode' has the FMI type Enumeration; Real, Integer and Boolean"):
        write_ssp(tmp_path / "bad.ssp", {"t": fmu}, [], {"t": {"mode": 2}})

    def edited(old, new):
        with zipfile.ZipFile(path) as z:
            files = {n: z.read(n) for n in z.namelist()}
        files["resources/t.ssv"] = files["resources/t.ssv"].replace(old.encode(), new.encode())
        out = tmp_path / "edited.ssp"
        with zipfile.ZipFile(out, "w") as z:
            for n, data in files.items():
                z.writestr(n, data)
        return read_ssp(out, tmp_path / "w2")

    with pytest.raises(SspError, match=r"ssv:Parameter 'n' .*: an ssv:Enumeration value for 't\.n' "
                                       r"\(FMI type Integer\)"):
        edited('<ssv:Integer value="7"/>', '<ssv:Enumeration value="fast"/>')
    with pytest.raises(SspError, match=r"enumeration item 'slow' is not one of off, fast of 't\.mode'"):
        edited('<ssv:Parameter name="n">\n      <ssv:Integer value="7"/>',
               '<ssv:Parameter name="mode">\n      <ssv:Enumeration value="slow"/>')
    m = edited('<ssv:Parameter name="n">\n      <ssv:Integer value="7"/>',
               '<ssv:Parameter name="mode">\n      <ssv:Enumeration value="fast"/>')
    assert m["slaves"]["t"]["parameters"]["mode"] == 2
    with pytest.raises(SspError, match=r"ssv:Parameter 'angle' .*: value in 'rad', 't\.angle' is in 'deg': unit "
                                       r"conversions are not done"):
        edited('unit="deg"/>', 'unit="rad"/>')
