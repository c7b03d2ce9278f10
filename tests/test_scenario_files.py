"""Scenario files at every edge: `extends` (+ --set) equals the file written by hand, each malformed
file under tests/malformed/ gets its one clear error (file, place, expectation), and the commands
that discover scenarios and components (validate, show, components, schema, --version, --help)."""
import json
import os
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import casadi as ca
import jsonschema
import numpy as np
import pytest

from blindgrasp import cli, discover, yamlfile
from blindgrasp.catalog import describe as describe_type
from blindgrasp.catalog import example, schema_dict
from blindgrasp.components import COMPONENT_TYPES
from blindgrasp.inspect_cmds import check, describe
from blindgrasp.runner import prepare
from blindgrasp.overrides import apply_override
from blindgrasp.scenario import Scenario, ScenarioError, ScenarioModel
from cli_inprocess import blindgrasp

HERE = Path(__file__).resolve().parent
MALFORMED = HERE / "malformed"
EXTENDS = HERE / "extends"
ROOT = HERE.parent

SETS = ["components.object.M=0.06", "components.controller.f_d=1.5", "components.controller.c[2]=0.008",
        "simulation.output_interval=0.01"]


def cli_run(*args, cwd=None):
    return blindgrasp(*args, cwd=cwd)


# -- extends ------------------------------------------------------------------------------------
def same_dae(a, b):
    """The two flattened systems are the same DAE: names, parameter values, expressions, values."""
    fa, fb = a.flat, b.flat
    assert (fa.x_names, fa.z_names, fa.p_names) == (fb.x_names, fb.z_names, fb.p_names)
    assert np.array_equal(np.array(fa.p_values), np.array(fb.p_values), equal_nan=True)
    assert str(fa.ode) == str(fb.ode) and str(fa.alg) == str(fb.alg)
    fun = [ca.Function("f", [f.x, f.z, f.p], [f.ode, f.alg]) for f in (fa, fb)]
    rng = np.random.default_rng(6)
    for _ in range(5):
        args = [rng.normal(size=v.numel()) for v in (fa.x, fa.z, fa.p)]
        for out_a, out_b in zip(fun[0](*args), fun[1](*args)):
            assert np.array_equal(np.array(out_a), np.array(out_b))


def test_extends_and_set_equal_the_file_written_by_hand():
    chained = Scenario.load(EXTENDS / "softer_heavier.yaml", SETS)
    by_hand = Scenario.load(EXTENDS / "softer_heavier_by_hand.yaml")
    assert [Path(f).resolve() for f in chained.files] == [EXTENDS / n for n in ("grasp.yaml", "softer.yaml",
                                                                               "softer_heavier.yaml")]
    assert "extends" not in chained.data and "description" not in chained.data      # null removed it
    assert chained.model == by_hand.model
    assert chained.initial_spec() == by_hand.initial_spec()
    pa, pb = prepare(chained), prepare(by_hand)
    same_dae(pa, pb)
    assert pa.flat.p_values[pa.flat.p_index("object.M")] == 0.06          # --set after the chain
    assert pa.flat.p_values[pa.flat.p_index("tip2.c")] == 800.0            # the middle file
    assert pa.flat.p_values[pa.flat.p_index("tip2.r")] == 0.02             # the base, merged key by key


def test_extends_changes_the_dae_where_it_says():
    base, child = prepare(Scenario.load(EXTENDS / "grasp.yaml")), prepare(Scenario.load(EXTENDS / "softer.yaml"))
    diff = {n for n, u, v in zip(base.flat.p_names, base.flat.p_values, child.flat.p_values) if u != v
            and not (np.isnan(u) and np.isnan(v))}
    assert diff == {"tip1.k", "tip2.k", "tip2.c", "object.theta0"}
    assert Scenario.load(EXTENDS / "softer.yaml").model.simulation.stop_time == 3.0


def test_shipped_soft_scenario_is_paper_2d_with_softer_tips(scenario_dir):
    soft = Scenario.load(scenario_dir / "paper_2d_soft.yaml")
    by_set = Scenario.load(scenario_dir / "paper_2d.yaml", [
        "components.tip1.k=1e5", "components.tip2.k=1e5", f"name={soft.model.name}",
        f"description='{soft.model.description}'"])
    assert soft.model == by_set.model
    same_dae(prepare(soft), prepare(by_set))
    assert soft.model.components["tip1"]["k"] == 1e5 and soft.model.components["tip1"]["c"] == 1000.0


def test_show_says_where_each_value_came_from():
    text = "\n".join(describe(check(EXTENDS / "softer_heavier.yaml", SETS)))
    block, comp = {}, None                   # "component.parameter" -> the rest of its line
    for line in text.splitlines():
        m = re.match(r"^  (\w+): (\w+)$", line)
        if m:
            comp = m.group(1)
        m = re.match(r"^      (\S+)\s+(.*)$", line)
        if m and comp:
            block[f"{comp}.{m.group(1)}"] = m.group(2)
    assert "--set components.object.M=0.06" in block["object.M"]
    assert "0.06 kg" in block["object.M"]
    assert re.search(r"extends \S*softer\.yaml:5", block["tip1.k"]) and "100000 N/m2" in block["tip1.k"]
    assert re.search(r"extends \S*grasp\.yaml:20", block["tip1.r"]) and "0.01 m" in block["tip1.r"]
    assert "default" in block["finger1.com"] and "default" in block["object.g"]
    assert "[2] --set components.controller.c[2]=0.008" in block["controller.c"]
    assert "[0.006, 0.008] N.m.s/rad" in block["controller.c"]
    assert "-0.174533 rad (-10 deg)" in block["object.theta0"]
    assert "finger1.tip -- tip1.frame_a" in text and "controller.torque1 -> finger1.torque" in text
    assert "22 differential states x, 10 algebraic variables z" in text   # 6 are the tips' discrete states
    assert "controller knowledge (controller)" in text and "mismatched" in text


def test_show_reports_bound_knowledge_and_mismatches(scenario_dir):
    bound = cli_run("show", scenario_dir / "paper_2d.yaml")
    assert bound.returncode == 0, bound.stderr
    assert re.search(r"^      radii\s+\[0.01, 0.02\] m\s+bound to tip1.r, tip2.r", bound.stdout, re.M)
    assert re.search(r"^      finger1.lengths .* bound to finger1.lengths ", bound.stdout, re.M)
    assert "mismatched (own value differs from the plant's): none" in bound.stdout
    own = cli_run("show", scenario_dir / "paper_2d.yaml", "--set", "components.controller.radii=[0.012, 0.02]")
    assert re.search(r"^      radii\s+\[0.012, 0.02\] m\s+--set components.controller.radii=\[0.012, 0.02\] "
                     r"\(own value; plant: tip1.r, tip2.r\)", own.stdout, re.M)
    assert "    controller.radii[1] = 0.012, but tip1.r = 0.01" in own.stdout
    assert "controller.radii[2]" not in own.stdout.split("mismatched")[1]        # equal to tip2.r: no mismatch


def test_the_resolved_scenario_reloads_to_the_same_dae(tmp_path):
    chained = Scenario.load(EXTENDS / "softer_heavier.yaml", SETS)
    (tmp_path / "scenario.yaml").write_text(chained.to_yaml())
    again = Scenario.load(tmp_path / "scenario.yaml")
    assert again.model == chained.model and again.files == [str(tmp_path / "scenario.yaml")]
    same_dae(prepare(chained), prepare(again))


def test_values_with_units_are_converted_to_si(scenario_dir):
    """'65 mm', '40 g', '3.0e5 N/m2' (the parameter's own unit), '-40 deg': the same DAE parameters and
    initial state as the SI numbers of paper_2d."""
    base = Scenario.load(scenario_dir / "paper_2d.yaml")
    units = Scenario.load(scenario_dir / "paper_2d.yaml", [
        "components.finger1.lengths=[65 mm, 3.9 cm, 0.026 m]", "components.object.M=40 g",
        "components.tip1.k=3.0e5 N/m2", "initial.values.finger2.q[1]=-40 deg"])
    flat, again = base.build().flatten(), units.build().flatten()
    np.testing.assert_array_equal(again.p_vector(), flat.p_vector())    # the extents: NaN until bound
    assert units.initial_spec().values == base.initial_spec().values


def test_a_file_extending_itself_through_another_is_refused_naming_both():
    with pytest.raises(ScenarioError) as err:
        Scenario.load(MALFORMED / "extends_cycle_a.yaml")
    assert re.search(r"cycle: \S*extends_cycle_a\.yaml -> \S*extends_cycle_b\.yaml -> \S*extends_cycle_a\.yaml",
                     str(err.value))


# -- malformed files: one clear error each ----------------------------------------------------------
# file -> fragments of its message: the place (line, key path, port or parameter) and the expectation.
EXPECTED = {
    "empty.yaml": ["empty.yaml: the file is empty", "expected a scenario mapping"],
    "only_comments.yaml": ["only_comments.yaml: the file is empty"],
    "top_level_list.yaml": ["top_level_list.yaml: expected a mapping", "at the top level, got a list"],
    "syntax_error.yaml": ["syntax_error.yaml:4:1: not valid YAML", "expected ',' or ']'"],
    "bad_indentation.yaml": ["bad_indentation.yaml:6:5: not valid YAML"],
    "duplicate_key.yaml": ["duplicate_key.yaml:7: duplicate key 'k' (first at line 5)"],
    "python_tag.yaml": ["python_tag.yaml:3: the YAML tag '!!python/object/apply:os.system' is not allowed",
                        "nothing is constructed"],
    "binary_tag.yaml": ["binary_tag.yaml:3: the YAML tag '!!binary' is not allowed"],
    "date_value.yaml": ["date_value.yaml:3: '2024-05-01' reads as a date", "expected a number or, quoted, text"],
    "octal_number.yaml": ["octal_number.yaml:4: '010' is ambiguous", "without ':' or a leading 0"],
    "boolean_key.yaml": ["boolean_key.yaml:4: key 'on' is read as bool, expected text"],
    "deep_nesting.yaml": ["deep_nesting.yaml:2: nested deeper than 32 levels"],
    "alias_bomb.yaml": ["alias_bomb.yaml:6: the document expands to more than 100000 nodes"],
    "recursive_alias.yaml": ["recursive_alias.yaml:3: an alias refers to a node that contains it"],
    "unknown_top_key.yaml": ["unknown_top_key.yaml:3: simulaton: unknown key 'simulaton'",
                             "did you mean 'simulation'?"],
    "unknown_nested_key.yaml": ["unknown_nested_key.yaml:4: simulation.stoptime: unknown key",
                                "did you mean 'stop_time'?", "expected one of: stop_time, output_interval"],
    "missing_components.yaml": ["the required key 'components' is missing at the top level",
                                "the required key 'connections' is missing"],
    "reltol_too_large.yaml": ["reltol_too_large.yaml:4: solver.reltol: expected a value less than or equal to "
                              "0.1, got 10"],
    "abstol_zero.yaml": ["abstol_zero.yaml:4: solver.abstol: expected a value greater than 0, got 0"],
    "jit_not_boolean.yaml": ["jit_not_boolean.yaml:4: solver.jit: expected a valid boolean, got 'fast'"],
    "stop_time_boolean.yaml": ["stop_time_boolean.yaml:4: simulation.stop_time: expected a number, got the "
                               "boolean True"],
    "stop_time_huge.yaml": ["stop_time_huge.yaml:4: simulation.stop_time: 1e+09 s sampled every 0.005 s is "
                            "2e+11 samples", "above the memory budget of 512 MiB",
                            "raise simulation.output_interval"],
    "output_interval_too_long.yaml": ["output_interval_too_long.yaml:4: simulation.output_interval: 10 s is "
                                      "longer than stop_time = 6 s"],
    "contact_loss_policy.yaml": ["contact_loss_policy.yaml:4: simulation.on_contact_loss: expected 'stop' or "
                                 "'continue', got 'pause'"],
    "output_format.yaml": ["output_format.yaml:4: output.format: expected 'csv' or 'parquet', got 'xlsx'"],
    "component_without_type.yaml": ["component_without_type.yaml:4: components.tip3: component 'tip3' needs a "
                                    "'type' (one of PlanarFinger, SoftTip"],
    "unknown_type.yaml": ["unknown_type.yaml:4: components.tip1.type", "unknown type 'SoftTipp'",
                          "did you mean 'SoftTip'?"],
    "unknown_parameter.yaml": ["unknown_parameter.yaml:4: components.finger2.mass", "unknown parameter 'mass'",
                               "did you mean 'masses'?"],
    "missing_parameter.yaml": ["missing_parameter.yaml:4: components.tip2", "missing parameter(s) k"],
    "component_not_mapping.yaml": ["component_not_mapping.yaml:4: components.tip2: expected a mapping, got 0.02"],
    "negative_stiffness.yaml": ["negative_stiffness.yaml:4: components.tip2.k", "'k' = -300000.0 [N/m2]",
                                "expected > 0"],
    "absurd_mass.yaml": ["absurd_mass.yaml:4: components.object.M", "'M' = 1e+300 kg is implausible",
                         "expected 1e-06 to 1000 kg"],
    "link_in_millimetres.yaml": ["link_in_millimetres.yaml:4: components.finger2.lengths",
                                 "'lengths[1]' = 65 m is implausible for a link length", "expected 0.0001 to 10 m"],
    "inclination_beyond_90deg.yaml": ["components.object.theta0", "'theta0' = 1.74533 rad is implausible",
                                      "|theta0| < 90 deg"],
    "non_numeric_parameter.yaml": ["non_numeric_parameter.yaml:4: components.tip1.k",
                                   "expected a number, or a number and a unit ('65 deg', '13 mm'), got 'soft'"],
    "length_in_degrees.yaml": ["length_in_degrees.yaml:4: components.finger1.lengths", "parameter 'lengths[1]'",
                               "'65 deg' is an angle; expected a length in m"],
    "unknown_unit.yaml": ["unknown_unit.yaml:4: components.tip1.k", "'3.0e5 N/mm2' is in unknown unit 'N/mm2'",
                          "expected a value in N/m2"],
    "initial_angle_in_metres.yaml": ["initial_angle_in_metres.yaml:5: initial.values.finger1.q",
                                     "'65 mm' is a length; expected an angle in rad"],
    "friction_limit_null.yaml": ["friction_limit_null.yaml:3: judgement.friction_limit: null would remove "
                                 "judgement.friction_limit", "write off to turn it off"],
    "wall_time_null_plain.yaml": ["wall_time_null_plain.yaml:5: simulation.max_wall_time", "null is ambiguous",
                                  "write off to turn it off"],
    "vector_for_scalar.yaml": ["vector_for_scalar.yaml:4: components.tip1.r", "'r' must be a number, got a list"],
    "wrong_vector_length.yaml": ["wrong_vector_length.yaml:4: components.finger1.masses",
                                 "'masses' needs 3 values (one per link), got 2"],
    "handedness.yaml": ["handedness.yaml:4: components.finger2.handedness", "must be +1 or -1, got 2"],
    "bad_component_name.yaml": ["bad_component_name.yaml:4: components.tip-3", "component name 'tip-3'",
                                "expected letters, digits and '_'"],
    "controller_one_finger.yaml": ["controller_one_finger.yaml:4: components.controller",
                                   "needs exactly 2 fingers, got 1"],
    "controller_same_finger_twice.yaml": ["controller_same_finger_twice.yaml:4: components.controller",
                                          "'fingers' lists 'finger1' twice"],
    "controller_unknown_finger.yaml": ["controller_unknown_finger.yaml:4: components.controller",
                                       "refers to unknown component 'finger3'"],
    "duplicate_connection.yaml": ["duplicate_connection.yaml:12: connections[9]", "connection [tip1.frame_b, "
                                  "object.surface1] is listed twice (first as connections[2])"],
    "reversed_duplicate_connection.yaml": ["reversed_duplicate_connection.yaml:12: connections[9]",
                                           "is listed twice (first as connections[4])"],
    "frame_connected_twice.yaml": ["frame_connected_twice.yaml:7: connections[4]", "tip1.frame_b is already "
                                   "connected to object.surface1 (connections[2]) and here to object.surface2",
                                   "Frame2D port may be connected once"],
    "input_driven_twice.yaml": ["input_driven_twice.yaml:14: connections[9]", "finger1.torque is already "
                                "connected to controller.torque1", "and here to hold.torque",
                                "signal input JointTorque port may be connected once"],
    "self_connection.yaml": ["self_connection.yaml:4: connections[1]", "connects a port to itself"],
    "connection_triple.yaml": ["connection_triple.yaml:4: connections[1]: expected a pair [component.port, "
                               "component.port]"],
    "connection_without_port.yaml": ["connection_without_port.yaml:4: connections[1]: 'finger1': expected "
                                     "'component.port'"],
    "unknown_port.yaml": ["unknown_port.yaml:4: connections[1]", "has no port 'tipp' (did you mean 'tip'?)",
                          "its ports are: tip, sensor, torque"],
    "unknown_component_in_connection.yaml": ["unknown_component_in_connection.yaml:4: connections[1]",
                                             "unknown component 'fingr2' (did you mean 'finger2'?)"],
    "incompatible_ports.yaml": ["incompatible_ports.yaml:4: connections[1]",
                                "a JointSensor port cannot be connected to a Frame2D port"],
    "unconnected_port.yaml": ["unconnected_port.yaml: unconnected ports tip2.frame_b", "object.surface2"],
    "short_initial_vector.yaml": ["short_initial_vector.yaml:5: initial.values.finger1.q: 2 values for "
                                  "finger1.q, which has 3 entries"],
    "initial_not_numeric.yaml": ["initial_not_numeric.yaml:5: initial.values.object.theta",
                                 "expected a number, or a number and a unit ('65 deg', '13 mm'), got 'thirty degrees'"],
    "initial_unknown_state.yaml": ["initial_unknown_state.yaml:5: initial.values.object.phi", "'object.phi': no such state",
                                   "object.theta"],
    "initial_given_and_free.yaml": ["initial_given_and_free.yaml:5: initial.values.object.x[1]", "'object.x[1]' is both given and "
                                    "free"],
    "initial_conditions_count.yaml": ["initial_conditions_count.yaml:3: initial", "1 conditions (tip1.dx) for 2 "
                                      "free states", "equally many"],
    "initial_unreachable.yaml": ["initial_unreachable.yaml:3: initial", "tip1.dx, tip2.dx = 0",
                                 "no solution found"],
    "extends_missing.yaml": ["extends_missing.yaml:2: extends: no such file 'paper_2d_nonexistent.yaml'"],
    "extends_not_a_name.yaml": ["extends_not_a_name.yaml:2: extends: expected the name of one scenario file"],
    "extends_cycle_a.yaml": ["extends_cycle_a.yaml: extends forms a cycle"],
    "extends_cycle_b.yaml": ["extends_cycle_b.yaml: extends forms a cycle"],
    "null_removes_nothing.yaml": ["null_removes_nothing.yaml:4: components.tip1.law: null removes an entry",
                                  "the base has none"],
    "name_not_text.yaml": ["name_not_text.yaml:3: name: expected a valid string, got ['paper', '2d']"],
    "max_steps_fraction.yaml": ["max_steps_fraction.yaml:4: solver.max_num_steps: expected a valid integer"],
    "not_utf8.yaml": ["not_utf8.yaml:1: not UTF-8 text (byte 0xe9 at offset 22)", "expected a YAML file in UTF-8"],
    "nothing_to_simulate.yaml": ["nothing_to_simulate.yaml:3: components: the system has no differential states",
                                 "nothing to simulate"],
    "empty_name.yaml": ["empty_name.yaml:3: name: String should have at least 1 character, got ''"],
    "infinite_parameter.yaml": ["infinite_parameter.yaml:4: components.tip1.c", "'c' = inf [N.s/m2] is not "
                                "physical"],
    "face_extent_negative.yaml": ["face_extent_negative.yaml:4: components.object.h2",
                                  "'h2' = -0.02 [m] is not physical: expected > 0", "extent of face 2"],
    # 3-D (they extend scenarios/paper_3d.yaml)
    "frame3d_to_frame2d.yaml": ["frame3d_to_frame2d.yaml: connections[1] (from ", "paper_3d.yaml:",
                                "connect(finger1.tip, tip1.frame_a)",
                                "a Frame3D port cannot be connected to a Frame2D port"],
    "spatial_inertia_shape.yaml": ["spatial_inertia_shape.yaml:4: components.finger1.inertias", "(SpatialFinger)",
                                   "'inertias' needs one triple [I_X, I_Y, I_Z] per link (2 links"],
    "quaternion_not_unit.yaml": ["quaternion_not_unit.yaml:3: initial", "object.unit_quat = 4.000e-02",
                                 "quaternion quat = (w, x, y, z) must have unit length"],
    "plate_negative_inertia.yaml": ["plate_negative_inertia.yaml:4: components.object.inertia",
                                    "'inertia[1]' = -1.889e-06 [kg.m2] is not physical", "expected > 0"],
    "plate_absurd_mass.yaml": ["plate_absurd_mass.yaml:4: components.object.M",
                               "'M' = 1e+300 kg is implausible", "expected 1e-06 to 1000 kg"],
    "two_base_joints.yaml": ["two_base_joints.yaml: components.controller", "(BlindGraspController3D)",
                             "finger1 and finger2 both have a base joint", "at most one finger may have one"],
    "base_joint_not_boolean.yaml": ["base_joint_not_boolean.yaml:4: components.finger2.base_joint",
                                    "'base_joint' must be true or false, got 1"],
    "unknown_spin.yaml": ["unknown_spin.yaml:4: components.tip2.spin", "'spin' = 'stiff'",
                          "expected one of viscous, free, locked"],
}


def test_every_malformed_file_has_its_expectation():
    files = sorted(p.name for p in MALFORMED.glob("*.yaml"))
    assert files == sorted(EXPECTED) and len(files) >= 30
    for p in MALFORMED.glob("*.yaml"):           # each says what is wrong with it
        assert p.read_bytes().startswith(b"#") or p.stat().st_size == 0, p.name


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_file_gets_one_clear_error(name):
    with pytest.raises(ScenarioError) as err:
        check(MALFORMED / name)
    msg = str(err.value)
    assert msg.startswith(str(MALFORMED / name)), msg             # names the file first
    for fragment in EXPECTED[name]:
        assert fragment in msg, msg


@pytest.mark.parametrize("name", ["duplicate_key.yaml", "absurd_mass.yaml", "frame_connected_twice.yaml",
                                  "stop_time_huge.yaml", "short_initial_vector.yaml", "empty.yaml"])
def test_malformed_file_through_the_cli(name, tmp_path):
    for cmd in (["validate"], ["run", "-o", tmp_path / "out"]):
        p = cli_run(cmd[0], MALFORMED / name, *cmd[1:])
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        assert p.stderr.startswith("error: ") and EXPECTED[name][-1] in p.stderr
        out = tmp_path / "out"
        assert not out.exists() or not any(out.iterdir())     # refused before anything was written


def test_python_tag_constructs_nothing(tmp_path):
    marker = tmp_path / "ran"
    bad = tmp_path / "bad.yaml"
    bad.write_text(f'name: !!python/object/apply:os.system ["touch {marker}"]\n')
    p = cli_run("validate", bad)
    assert p.returncode == 2 and "is not allowed" in p.stderr and not marker.exists()


def test_size_limit_is_checked_before_parsing(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("name: big\n" + "#" * yamlfile.MAX_BYTES)
    with pytest.raises(ScenarioError, match=rf"big.yaml: {yamlfile.MAX_BYTES + 10} bytes, above the "
                                            rf"{yamlfile.MAX_BYTES} bytes"):
        Scenario.load(big)


def test_depth_limit_holds_far_beyond_python_recursion(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("a: " + "[" * 200_000 + "]" * 200_000 + "\n")
    with pytest.raises(ScenarioError, match="nested deeper than 32 levels"):
        Scenario.load(deep)


def test_yaml_12_numbers_and_merge_keys():
    data, lines = yamlfile.parse("a: 1e-3\nb: 3.0e5\nc: .5\nd: 1_000\nbase: &b {x: 1}\ne: {<<: *b, y: 2}\n", "t")
    assert data == {"a": 1e-3, "b": 3e5, "c": 0.5, "d": 1000, "base": {"x": 1}, "e": {"x": 1, "y": 2}}
    assert lines[("e", "y")] == 6


# -- command-line edges ---------------------------------------------------------------------------
@pytest.mark.parametrize("args, fragments", [
    (["validate", "scenarios/paper_2d.yaml", "--set", "components.objct.M=0.1"],
     ["override 'components.objct.M=0.1': no component 'objct'", "did you mean 'object'?"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "simulaton.stop_time=1"],
     ["no key 'simulaton' at the top level", "did you mean 'simulation'?"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "components.tip1.kk=1"],
     ["components.tip1.kk (from --set components.tip1.kk=1)", "unknown parameter 'kk'", "did you mean 'k'?"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "simulation.stop_time=1e9"],
     ["simulation.stop_time (from --set simulation.stop_time=1e9)", "above the memory budget"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "components.controller.c[3]=1"],
     ["components.controller.c", "has 2 entries; expected an index 1 .. 2"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "simulation.stop_time"], ["expected key.path=value"]),
    (["run", "scenarios/paper_2d.yaml", "-o", "{tmp}", "--set", "initial.values.object.phi=0"],
     ["initial.values.object.phi (from --set initial.values.object.phi=0): initial value 'object.phi': no such"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "initial.conditions=[tip1.dx, tip2.dxx]"],
     ["initial.conditions[2] (from --set", "initial condition 'tip2.dxx': no such variable"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "judgement.friction_limit=null"],
     ["override 'judgement.friction_limit=null': null would remove judgement.friction_limit", "write off"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "components.controller.finger3.lengths=[0.07]"],
     ["no key 'finger3' in components.controller", "finger1, finger2, fingers"]),
    (["validate", "scenarios/paper_2d.yaml", "--set", "components.finger1.lengths=[65 deg, 0.039, 0.026]"],
     ["components.finger1.lengths (from --set", "'65 deg' is an angle; expected a length in m"]),
    (["validate", "scenarios"], ["scenarios: is a directory; expected a scenario YAML file"]),
    (["validate", "scenarios/nothing.yaml"], ["scenarios/nothing.yaml: no such scenario file"]),
    (["show", "tests/malformed/absurd_mass.yaml"], ["implausible for an object mass"]),
    (["components", "SoftTp"], ["no component type 'SoftTp' (did you mean 'SoftTip'?)"]),
])
def test_cli_edges(args, fragments, tmp_path):
    p = cli_run(*[str(a).replace("{tmp}", str(tmp_path)) for a in args], cwd=ROOT)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    for f in fragments:
        assert f in p.stderr, p.stderr


@pytest.mark.parametrize("route", ["extends", "off", "false"])
def test_friction_not_judged_through_extends_and_set(route, tmp_path):
    """friction_limit off, through extends and --set, is honoured: the paper_2d start needs mu 1.09
    for a moment (its comment) and 0.3 s of it at mu 0.2 is friction_exceeded; off, it is not judged."""
    short = ["simulation.stop_time=0.3"]
    strict = prepare(Scenario.load(ROOT / "scenarios" / "paper_2d.yaml", short + ["judgement.friction_limit=0.2"]))
    if route == "extends":
        scenario = Scenario.load(EXTENDS / "friction_off.yaml", short)
    else:
        scenario = Scenario.load(ROOT / "scenarios" / "paper_2d.yaml", short + [f"judgement.friction_limit={route}"])
    assert scenario.problem().judgement.friction_limit is None
    judged, off = strict.simulate().summary(), prepare(scenario).simulate().summary()
    assert judged["outcome"] == "friction_exceeded" and off["outcome"] != "friction_exceeded"
    assert off["friction_limit"] is None


def test_a_documented_mapping_key_absent_from_the_file_can_be_set():
    """`--set components.controller.finger1.lengths=...` (the controller's own model of finger 1, a
    documented key the file does not have): a model mismatch of that one entry, no "did you mean"."""
    scenario = Scenario.load(ROOT / "scenarios" / "paper_2d.yaml",
                             ["components.controller.finger1.lengths=[0.07, 0.039, 0.026]"])
    flat = scenario.build().flatten()
    assert flat.p_values[flat.p_index("controller.finger1.lengths[1]")] == 0.07
    assert [m["name"] for m in flat.mismatches()] == ["controller.finger1.lengths[1]"]


def test_an_unexpected_exception_is_one_line_not_a_traceback(monkeypatch, capsys):
    def broken(args):
        raise RuntimeError("casadi/core/integrator.cpp:759: deep inside\nAssertion failed")
    monkeypatch.setattr(discover, "_validate", broken)
    assert cli.main(["validate", "scenarios/paper_2d.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unexpected RuntimeError: Assertion failed") and "Traceback" not in err
    monkeypatch.setenv("BLINDGRASP_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["validate", "scenarios/paper_2d.yaml"])


def test_output_place_checked_before_simulating(tmp_path):
    a_file = tmp_path / "results.csv"
    a_file.write_text("keep me")
    cases = [(["run", "scenarios/paper_2d.yaml", "-o", a_file], "exists and is not a directory; expected an output directory"),
             (["run", "scenarios/paper_2d.yaml", "-o", a_file / "sub"], "cannot create or write in"),
             (["run", "scenarios/paper_2d.yaml", "-o", "/proc/blindgrasp/out"], "cannot create or write in"),
             (["export-controller", "scenarios/paper_2d.yaml", "-o", tmp_path], "is a directory; expected the path")]
    for args, fragment in cases:
        p = cli_run(*args, cwd=ROOT)
        assert p.returncode == 2 and fragment in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert "simulated" not in p.stdout
    assert a_file.read_text() == "keep me"


def test_set_null_removes_and_a_new_section_is_created(scenario_dir):
    sc = Scenario.load(scenario_dir / "paper_2d.yaml", ["components.tip1.alpha=null", "initial.free=null",
                                                         "initial.conditions=[]"])
    assert "alpha" not in sc.data["components"]["tip1"] and sc.model.initial.free == {}
    tiny = Scenario.from_dict({k: v for k, v in sc.data.items() if k != "solver"}, "t.yaml")
    assert tiny.model.solver.reltol == 1e-10
    data = {k: v for k, v in sc.data.items() if k != "solver"}
    apply_override(data, tiny.origins, "solver.reltol=1e-6", ScenarioModel)
    assert data["solver"] == {"reltol": 1e-6}


# -- discovery commands ---------------------------------------------------------------------------
def test_validate_prints_the_dae_sizes(scenario_dir):
    p = cli_run("validate", scenario_dir / "paper_2d_soft.yaml")
    assert p.returncode == 0, p.stderr
    flat = check(scenario_dir / "paper_2d_soft.yaml").prepared.flat
    assert p.stdout.startswith("OK ") and len(p.stdout.splitlines()) == 1
    assert f"{len(flat.x_names)} states, {len(flat.z_names)} algebraic variables, {len(flat.p_names)} parameters" \
        in p.stdout
    assert "consistent initial state (tip1.dx, tip2.dx = 0)" in p.stdout


def test_validate_compiles_nothing(scenario_dir):
    checked = check(scenario_dir / "paper_2d.yaml")          # the file asks for jit: true
    assert checked.scenario.model.solver.jit is True
    assert checked.prepared.simulator.options.jit is False
    assert checked.x0 is not None and np.all(np.isfinite(checked.x0))


def test_show_gives_the_solved_initial_state(scenario_dir):
    checked = check(scenario_dir / "paper_2d.yaml")
    flat = checked.prepared.flat
    p = np.array(flat.p_values, float)
    for idx, expr in flat.captures:                           # q_i(0) captured from the state
        p[idx] = np.array(ca.Function("c", [flat.x], [expr])(checked.x0)).ravel()
    for cond in ("tip1.dx", "tip2.dx"):                      # the conditions hold at the state shown
        value = ca.Function("f", [flat.x, flat.z, flat.p], [flat.expr(cond)])(checked.x0, 0, p)
        assert abs(float(value)) < 1e-10, cond
    text = "\n".join(describe(checked))
    x1 = checked.x0[flat.x_names.index("object.x[1]")]
    assert f"  solved: object.x[1] = {x1:.6g}" in text and "so that tip1.dx, tip2.dx = 0" in text


def test_show_exits_2_when_the_initial_state_fails():
    p = cli_run("show", MALFORMED / "initial_unreachable.yaml")
    assert p.returncode == 2 and "components" in p.stdout and "no solution found" in p.stdout


def test_components_lists_every_type_from_the_classes():
    p = cli_run("components")
    assert p.returncode == 0
    for type_name, cls in COMPONENT_TYPES.items():
        text = "\n".join(describe_type(type_name))
        assert f"{type_name}:" in p.stdout
        inst = example(cls)
        assert inst is not None, type_name
        for port in inst.ports.values():
            assert re.search(rf"^    {port.name}\s+{port.type_name}", text, re.M), (type_name, port.name)
        for key, params in inst.parameters.items():
            line = next(l for l in text.splitlines() if l.strip().startswith(key + " "))
            unit = params[0].unit
            assert unit == "1" or f" {unit} " in line, (type_name, key, line)
    tip = "\n".join(describe_type("SoftTip"))
    assert "paper equations: 1, 2, 5-7, 9-10" in tip
    assert re.search(r"^    k\s+N/m2\s+required\s+stiffness", tip, re.M)
    assert re.search(r"^    alpha\s+1/s\s+50\s+Baumgarte", tip, re.M)
    assert "f[2] N" in tip and "flows" in tip
    ctrl = "\n".join(describe_type("BlindGraspController", full=True))
    assert "paper equations: 18-20" in ctrl and "M^(0)" in ctrl          # the docstring in full


def test_schema_accepts_the_scenarios_and_refuses_bad_ones(scenario_dir):
    p = cli_run("schema")
    assert p.returncode == 0
    schema = json.loads(p.stdout)
    assert schema == json.loads(json.dumps(schema_dict()))
    validator = jsonschema.Draft202012Validator(schema)
    for path in [*scenario_dir.glob("*.yaml"), *EXTENDS.glob("*.yaml")]:
        data, _ = yamlfile.read(path)
        assert not list(validator.iter_errors(data)), path
    data, _ = yamlfile.read(scenario_dir / "paper_2d.yaml")
    for bad in ({"tip1": {"type": "SoftTip", "r": 0.01, "c": 1.0}},              # k missing
                {"tip1": {"type": "SoftTip", "r": 0.01, "k": 1.0, "c": 1.0, "mass": 1}},
                {"tip1": {"type": "SoftTipp"}}):
        assert list(validator.iter_errors({**data, "components": {**data["components"], **bad}}))
    assert list(validator.iter_errors({**data, "simulation": {"stoptime": 1}}))


def test_version_and_help_on_every_command():
    p = cli_run("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"blindgrasp {version('blindgrasp')}"
    commands = re.findall(r"^    (\S+)", cli_run("--help").stdout, re.M)
    assert {"run", "validate", "show", "components", "schema", "export-controller", "cosim"} <= set(commands)
    for command in commands:
        p = cli_run(command, "--help")
        assert p.returncode == 0 and "examples:" in p.stdout, command


def test_readme_usage_lines_parse_and_name_the_venv(monkeypatch):
    readme = (ROOT / "README.md").read_text()
    use = readme.split("## Use", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    lines = [l.split("#")[0].strip() for l in use.replace("\\\n", " ").splitlines()]
    assert any(l.startswith(". .venv/bin/activate") for l in lines)
    commands = [l for l in lines if l.startswith("blindgrasp ")]
    assert {c.split()[1] for c in commands} >= {"run", "validate", "show", "components", "schema"}
    calls = []                                   # each line parses and reaches its command
    for name in ("_run", "_export", "_export_plant", "_export_ssp", "_cosim"):
        monkeypatch.setattr(cli, name, lambda args: calls.append(args.command) or 0)
    for name in ("_validate", "_show", "_components", "_schema", "check_output"):
        monkeypatch.setattr(discover, name, lambda args: calls.append(args.command) or 0)
    from blindgrasp.sweep import cli as sweep_cli
    monkeypatch.setattr(sweep_cli, "sweep_command", lambda args: calls.append(args.command) or 0)
    for c in commands:
        args = [a.strip("'\"") for a in c.split()[1:]]
        if args[0] != "--version":
            assert cli.main(args) == 0 and calls[-1] == args[0], c
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}   # as activate does
    p = subprocess.run(["blindgrasp", "validate", "scenarios/paper_2d.yaml"], cwd=ROOT, env=env,
                       capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("OK "), p.stderr
