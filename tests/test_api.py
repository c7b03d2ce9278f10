"""The Python side: short reprs, docstrings on the public API, parameters by name, and the
YAML <-> Python round trip (a system written out as a scenario file flattens to the same DAE)."""
import inspect
import re

import casadi as ca
import numpy as np
import pytest
import yaml

import blindgrasp.components as components
import blindgrasp.solver as solver
from blindgrasp.components.errors import ModelError
from blindgrasp.components.system import FlatSystem
from blindgrasp.scenario import Scenario, ScenarioError


def test_reprs_are_short(paper_2d):
    prepared, result = paper_2d
    system = prepared.system
    objects = [prepared, result, system, prepared.flat, prepared.problem, *system.components.values(),
               *system.components["controller"].parameter_list()[:3],
               *[p for c in system.components.values() for p in c.ports.values()]]
    for obj in objects:
        assert len(repr(obj)) < 200, repr(obj)[:300]
    f = prepared.flat
    assert repr(prepared) == (f"Prepared('paper_2d': {f.x.numel()} states, {f.z.numel()} algebraic, "
                              f"{f.p.numel()} parameters, t = 0..6 s)")
    assert repr(result).startswith("Result(ok, 1201 samples")
    assert repr(system.components["controller"].parameters["radii"][0]) == \
        "Parameter(controller.radii[1] = tip1.r: 0.01 [m])"


def _public(cls):
    for name, member in vars(cls).items():
        if not name.startswith("_") and (inspect.isfunction(member) or isinstance(member, property)):
            yield name, member


def test_public_api_has_docstrings():
    missing = []
    for mod in (components, solver):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if not inspect.getdoc(obj):
                missing.append(f"{mod.__name__}.{name}")
            if inspect.isclass(obj):
                for cls in obj.__mro__:
                    if cls.__module__.startswith("blindgrasp."):
                        missing += [f"{cls.__name__}.{m}" for m, f in _public(cls) if not f.__doc__]
    assert not missing, sorted(set(missing))


def test_parameters_by_name_equal_the_full_vector(paper_2d):
    prepared, _ = paper_2d
    names = prepared.flat.p_names
    assert list(prepared.parameters) == [n for n in names if ".q0[" not in n]   # q_i(0): captured
    assert prepared.parameters["tip1.r"] == 0.010 and "controller.radii[1]" not in prepared.parameters
    p = np.array(prepared.flat.p_values)
    p[names.index("tip2.k")] = 2.0e5
    p[names.index("finger1.lengths[3]")] = 0.030
    by_vector = prepared.flat.p_vector(p)
    by_name = prepared.flat.p_vector({"tip2.k": 2.0e5, "finger1.lengths": [0.065, 0.039, 0.030]})
    np.testing.assert_array_equal(by_vector, by_name)
    assert np.array_equal(prepared.flat.p_vector(None), np.array(prepared.flat.p_values), equal_nan=True)


@pytest.mark.parametrize("given, message", [
    ({"object.M": -0.04}, "component 'object': parameter 'M' = -0.04 [kg] is not physical: expected > 0"),
    ({"object.M": float("nan")}, "component 'object': parameter 'M' = nan [kg] is not physical"),
    ({"tip1.c": -5}, "component 'tip1': parameter 'c' = -5.0 [N.s/m2] is not physical: expected >= 0"),
    ({"finger1.lengths": [0.065, -0.039, 0.026]}, "component 'finger1': parameter 'lengths[2]' = -0.039 [m]"),
    ({"object.M": 1e300}, "component 'object': parameter 'M' = 1e+300 kg is implausible for an object mass: "
                          "expected 1e-06 to 1000 kg"),
    ({"tip2.k": 1e20}, "component 'tip2': parameter 'k' = 1e+20 N/m2 is implausible for a tip stiffness"),
])
def test_simulate_checks_its_parameters_as_a_scenario_does(paper_2d, scenario_dir, given, message):
    """simulate(p) refuses what the component (and so a scenario file or --set) refuses, naming the
    parameter and what it expects, before anything runs (no 'contact lost' for a negative mass)."""
    prepared, _ = paper_2d
    with pytest.raises(ModelError, match=re.escape(message)):
        prepared.simulate(given)
    p = prepared.flat.p_vector()                       # the full vector: the same check
    name, value = next(iter(given.items()))
    if not isinstance(value, list):
        p[prepared.flat.p_names.index(name)] = value
        with pytest.raises(ModelError, match=re.escape(message)):
            prepared.simulate(p)
        with pytest.raises(ScenarioError, match=re.escape(message)):     # building the system checks it
            Scenario.load(scenario_dir / "paper_2d.yaml", [f"components.{name}={value}"]).problem().build()


def test_a_component_built_in_python_is_checked_as_in_a_file():
    """System.add's components check their values in their constructors, the plausible ranges
    included (components/plausible.py): the message of the scenario file's, before anything is built."""
    from blindgrasp.components import RigidObject2D
    with pytest.raises(ModelError, match=re.escape("component 'object': parameter 'M' = 1e+300 kg is implausible")):
        RigidObject2D("object", M=1e300, I=1.248e-5, l1=0.013, l2=0.023, h=0.05, theta0=0.0)
    assert RigidObject2D("object", M=0.04, I=1.248e-5, l1=0.013, l2=0.023, h=0.05, theta0=0.0).value("M") == 0.04


def assert_same_dae(a: FlatSystem, b: FlatSystem):
    """Same names, values, bindings; the same expressions, symbolically and at random points."""
    assert (a.x_names, a.z_names, a.p_names, a.bindings) == (b.x_names, b.z_names, b.p_names, b.bindings)
    assert np.array_equal(a.p_values, b.p_values, equal_nan=True)
    assert str(a.ode) == str(b.ode) and str(a.alg) == str(b.alg)
    fa = ca.Function("a", [a.x, a.z, a.p], [a.ode, a.alg, a.energy])
    fb = ca.Function("b", [b.x, b.z, b.p], [b.ode, b.alg, b.energy])
    rng = np.random.default_rng(1)
    p0 = np.nan_to_num(np.array(a.p_values), nan=0.3)
    for _ in range(20):
        x, z = rng.normal(size=a.x.numel()), rng.normal(size=a.z.numel())
        p = p0 * (1 + 0.1 * rng.normal(size=p0.size))
        for u, v in zip(fa(x, z, p), fb(x, z, p)):
            np.testing.assert_allclose(np.array(u), np.array(v), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("name", ["paper_2d", "two_two_links", "three_three_links"])
def test_yaml_python_yaml_round_trip_gives_the_same_dae(scenario_dir, name):
    scenario = Scenario.load(scenario_dir / f"{name}.yaml")
    text = yaml.safe_dump(scenario.problem().to_dict(), sort_keys=False)       # a scenario file
    again = Scenario.from_dict(yaml.safe_load(text), "round-trip.yaml")
    assert_same_dae(scenario.build().flatten(), again.build().flatten())
    pa, pb = scenario.problem(), again.problem()
    assert (pa.initial, pa.solver, pa.stop_time, pa.output_interval) == \
        (pb.initial, pb.solver, pb.stop_time, pb.output_interval)


def test_a_python_system_with_a_mismatch_writes_itself_out(scenario_dir):
    data = yaml.safe_load((scenario_dir / "paper_2d.yaml").read_text())
    data["components"]["controller"]["radii"] = [0.012, 0.020]
    data["components"]["controller"]["finger2"] = {"masses": [0.05, 0.04]}
    system = Scenario.from_dict(data).build()
    doc = system.to_dict()
    assert doc["components"]["controller"]["radii"] == [0.012, 0.020]
    assert doc["components"]["controller"]["fingers"] == ["finger1", "finger2"]
    assert "radii" not in Scenario.load(scenario_dir / "paper_2d.yaml").build().to_dict()["components"]["controller"]
    again = Scenario.from_dict({**data, **yaml.safe_load(yaml.safe_dump(doc, sort_keys=False))}).build()
    assert again.mismatches() == system.mismatches() and len(system.mismatches()) == 2
    assert_same_dae(system.flatten(), again.flatten())
