"""What a user sees of a 3-D run (Sec. VI): the Fig. 6/7 panels, the joints figure, the pinch on 3-D
axes, results.csv with a unit for every column, the judged summary, and validate/show/components/
schema on a 3-D scenario. One short run of scenarios/paper_3d.yaml (0.2 s, the right finger's plane
turned 4 deg about the vertical at the start) is shared by the figure and animation tests."""
import json
import re
from pathlib import Path

import casadi as ca
import jsonschema
import numpy as np
import pytest

from blindgrasp.components import plausible
from blindgrasp.animation3d import Pinch3D, to_plot
from blindgrasp.catalog import example, schema_dict
from blindgrasp.components import COMPONENT_TYPES
from blindgrasp.components.kinematics3d import SpatialChainGeometry, link_frames
from blindgrasp.report import figure_title
from blindgrasp.results import read_csv
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.diagnostics3d import PANELS_3D
from blindgrasp.plots import fig6_figure, joints_figure, outcome_phrase
from cli_inprocess import blindgrasp

ROOT = Path(__file__).resolve().parent.parent
PAPER_3D = ROOT / "scenarios" / "paper_3d.yaml"
SHORT = ["simulation.stop_time=0.2", "simulation.output_interval=0.002"]
SETS = [*SHORT, "initial.values.finger2.q[1]=4 deg"]     # q_20(0): finger 2 out of the plane z = 0
TYPES_3D = ("SpatialFinger", "SoftTip3D", "RigidObject3D", "BlindGraspController3D")


def cli(*args):
    return blindgrasp(*args)


@pytest.fixture(scope="module")
def run3d():
    scenario = Scenario.load(PAPER_3D, SETS)
    prepared = prepare(scenario)
    result = prepared.simulate()
    assert result.ok, result.message
    return scenario, prepared, result


def _labelled(ax):
    """label -> line of the lines an axes draws for data (not its zero line)."""
    return {line.get_label(): line for line in ax.lines if not line.get_label().startswith("_")}


# -- figures ------------------------------------------------------------------------------------
def test_fig6_has_the_paper_panels_with_the_run_data(run3d):
    scenario, _, result = run3d
    title = figure_title(scenario)
    fig = fig6_figure(result, title)
    firsts, wholes = fig.axes[0::2], fig.axes[1::2]          # each panel: the transient, the horizon
    assert [ax.get_title(loc="left") for ax in firsts] == [label for label, _, _ in PANELS_3D]
    units = {"N": "[N]", "kg": "[kg]", "N.m": "[N$\\cdot$m]", "rad": "[rad]", "m": "[m]", "J": "[J]"}
    assert [ax.get_ylabel() for ax in firsts] == [units[unit] for _, _, unit in PANELS_3D]
    for first, whole, (_, columns, _) in zip(firsts, wholes, PANELS_3D):
        lines = _labelled(whole)
        assert list(lines) == columns
        for col, line in lines.items():
            assert np.array_equal(line.get_xdata(), result.time)
            assert np.array_equal(line.get_ydata(), result[col], equal_nan=True), col
        assert first.get_shared_y_axes().joined(first, whole)           # one y scale: the unit holds for both
        assert whole.get_xlim() == (0.0, 0.2) and first.get_xlim() == (0.0, 0.1)   # short run: half of it
    plotted = {col for _, columns, _ in PANELS_3D for col in columns}
    paper = {"delta_f1", "delta_f2", "delta_lambdaY1", "delta_lambdaY2", "delta_lambdaZ1", "delta_lambdaZ2",
             "delta_M", "delta_N1", "delta_N2", "delta_N0", "S_Y", "S_Z"}        # the layout of Figs. 6-7
    assert paper <= plotted
    head = fig._suptitle.get_text().splitlines()
    assert head[1:] == title.splitlines() == [scenario.model.description, "--set " + ", ".join(SETS)]
    summary = result.summary()
    assert head[0] == f"paper_3d — {outcome_phrase(summary)}"
    assert head[0].startswith(f"paper_3d — {summary['outcome'].replace('_', ' ')} (")      # the judged word


def test_a_panel_spec_naming_a_missing_column_is_refused(run3d):
    from blindgrasp.plots import panel_figure
    _, _, result = run3d
    with pytest.raises(ValueError, match="needs the columns delta_lambda1, which this run does not have"):
        panel_figure(result, [("(a) forces", ["f1", "delta_lambda1"], "N")])


def test_joints_figure_shows_every_joint_and_both_tangential_forces(run3d):
    _, _, result = run3d
    fig = joints_figure(result, "t")
    aq, au, af, al = fig.axes[1::2]                 # the horizon axes of each panel (the legends)
    assert len(_labelled(aq)) == 2 + 3 == len(_labelled(au))         # finger 2 has the base joint q_20
    lam = _labelled(al)
    assert set(lam) == {f"tip{i} $\\lambda_{{{a}{i}}}$" for i in (1, 2) for a in "YZ"}
    assert np.array_equal(lam["tip2 $\\lambda_{Z2}$"].get_ydata(), result["tip2.lambda_Z"])
    assert np.array_equal(_labelled(af)["tip1 $f_1$"].get_ydata(), result["tip1.f"])


# -- animation ----------------------------------------------------------------------------------
def _chain_from_kinematics(prepared, result, finger, k):
    """Joint centres and tip centre of a finger at sample k: kinematics3d.link_frames with the
    component's parameter values (numbers, not the flattened DAE's symbols)."""
    comp = prepared.flat.components[finger]
    g = comp.geometry
    geom = SpatialChainGeometry(ca.DM(comp.value("lengths")), ca.DM(comp.value("com")), ca.DM(comp.value("base")),
                                g.handedness, g.base_joint)
    q = ca.DM([result[f"{finger}.q[{j + 1}]"][k] for j in range(comp.n)])
    frames, tip = link_frames(geom, q)
    return np.array([np.array(ca.evalf(p)).ravel() for _, p, _ in frames] + [np.array(ca.evalf(tip)).ravel()])


def _base(line):
    """A Line3D's points back in the base frame (the plot draws (x, z, -y))."""
    x, y, z = line.get_data_3d()
    return np.column_stack([x, -z, y])


def test_first_frame_draws_the_fingers_where_the_kinematics_puts_them(run3d):
    _, prepared, result = run3d
    scene = Pinch3D(prepared, result, "paper_3d")
    scene.draw(0)
    assert set(scene.links) == {"finger1", "finger2"}
    for finger, line in scene.links.items():
        expected = _chain_from_kinematics(prepared, result, finger, 0)
        assert np.allclose(_base(line), expected, rtol=0, atol=1e-12), finger
        tip = np.array([result[f"{finger}.tip.r[{j}]"][0] for j in (1, 2, 3)])
        assert np.allclose(expected[-1], tip, atol=1e-12)                # the chain ends at the tip frame
    assert abs(_base(scene.links["finger2"])[-1, 2]) > 1e-3               # q_20 = 4 deg: out of the plane
    for i, tip in enumerate(("tip1", "tip2"), start=1):
        centre = np.array([result[f"{tip}.frame_a.r[{j}]"][0] for j in (1, 2, 3)])
        r = prepared.flat.components[tip].value("r")
        for ring in scene.spheres[tip]:
            pts = _base(ring)
            assert np.allclose(np.linalg.norm(pts - centre, axis=1), r, atol=1e-12)
        contact = np.array([result[f"{tip}.contact[{j}]"][0] for j in (1, 2, 3)])
        assert np.allclose(_base(scene.forces[tip])[0], contact, atol=1e-12)
        # the plate's face i is centred on the object's surface frame i
        face = np.array(scene._faces(0)[i - 1])
        surface = np.array([result[f"object.surface{i}.r[{j}]"][0] for j in (1, 2, 3)])
        assert np.allclose(face.mean(axis=0), to_plot(surface), atol=1e-12)


def test_the_animation_moves_with_the_run(run3d, tmp_path):
    from PIL import Image, ImageChops

    from blindgrasp.animation3d import animate3d
    _, prepared, result = run3d
    scene = Pinch3D(prepared, result)
    last = len(result.time) - 1
    scene.draw(last)
    for finger, line in scene.links.items():
        assert np.allclose(_base(line), _chain_from_kinematics(prepared, result, finger, last), atol=1e-12)
    path = animate3d(prepared, result, tmp_path / "pinch.gif", frames=4)
    with Image.open(path) as im:
        assert im.n_frames == 4
        first = im.convert("RGB")
        im.seek(im.n_frames - 1)
        final = im.convert("RGB")
    assert ImageChops.difference(first, final).getbbox() is not None


# -- the command line ---------------------------------------------------------------------------
def test_run_writes_the_3d_outputs_with_a_unit_for_every_column(tmp_path):
    out = tmp_path / "out"
    sets = [a for s in SHORT for a in ("--set", s)]
    p = cli("run", PAPER_3D, "-o", out, "--plots", "--animate", "--no-progress", "--columns", "all", *sets)
    assert p.returncode == 1, p.stdout + p.stderr                # judged: 0.2 s of 400 s does not settle
    assert {f.name for f in out.iterdir()} == {"results.csv", "results.units.json", "summary.json",
                                               "scenario.yaml", "fig6.png", "joints.png", "pinch.gif"}
    cols = read_csv(out / "results.csv")
    units = json.loads((out / "results.units.json").read_text())["units"]
    assert list(units) == list(cols)
    assert not [n for n, u in units.items() if not u]
    names, plotted = list(cols), list(dict.fromkeys(c for _, columns, _ in PANELS_3D for c in columns))
    states = names.index("object.w[3]") + 1               # time, the states, then the panels' columns
    assert names[0] == "time" and names[states:states + len(plotted)] == plotted
    expected = {"time": "s", "finger2.q[1]": "rad", "object.quat[1]": "1", "object.R[5]": "1",
                "object.w[2]": "rad/s", "tip1.lambda[2]": "N", "tip1.lambda_Z": "N", "tip2.f": "N",
                "delta_lambdaZ1": "N", "delta_N0": "N", "delta_M": "kg", "S_Y": "N.m", "W": "J",
                "controller.N_hat0": "N", "finger2.torque.u[1]": "N.m", "tip1.friction_ratio": "1"}
    assert {n: units[n] for n in expected} == expected
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "not_settled" and summary["contact_kept"]
    assert summary["min_normal_force"] == pytest.approx(min(cols["tip1.f"][1:].min(), cols["tip2.f"][1:].min()))
    assert {"delta_lambdaY1", "delta_N0", "S_Z"} <= set(summary["settling_time"])
    assert "fig6.png" in summary["files"] and "figures_error" not in summary
    assert p.stdout.startswith("paper_3d: NOT SETTLED") and "contact   min f" in p.stdout
    again = cli("validate", out / "scenario.yaml")                       # what was run, runnable again
    assert again.returncode == 0, again.stderr


def test_validate_and_show_a_3d_scenario():
    p = cli("validate", PAPER_3D)
    assert p.returncode == 0 and re.search(r"29 states, 15 algebraic variables", p.stdout), p.stdout + p.stderr
    p = cli("show", PAPER_3D, "--set", "components.controller.radii=[0.012, 0.01]")
    assert p.returncode == 0, p.stderr
    text = p.stdout
    assert re.search(r"^  finger2: SpatialFinger$", text, re.M)
    assert re.search(r"^      tip\s+Frame3D\s+tip2.frame_a$", text, re.M)
    assert re.search(r"^    structural \(choose the equations\): handedness = -1 \(line \d+\), base_joint = true "
                     r"\(line \d+\)$", text, re.M)
    assert "gravity_compensation = true (line" in text
    assert re.search(r"^      finger2.base\s+\[0.063, 0, 0\] m\s+bound to finger2.base", text, re.M)
    assert re.search(r"^      radii\s+\[0.012, 0.01\] m\s+--set components.controller.radii", text, re.M)
    assert "controller knowledge (controller)" in text
    assert re.search(r"^    controller.radii\[1\] = 0.012, but tip1.r = 0.01$", text, re.M)
    assert re.search(r"solved: finger2.q\[3\] = [\d.]+ \([\d.]+ deg\)", text)


def test_components_documents_the_3d_types():
    p = cli("components", "SpatialFinger")
    assert p.returncode == 0
    assert re.search(r"^    inertias\s+kg.m2\s+required\s+.*\(3 per link\); plausible 1e-15 .. 1000$", p.stdout, re.M)
    assert re.search(r"^    base_joint\s+false\s+true: a base joint q_0", p.stdout, re.M)
    p = cli("components", "BlindGraspController3D")
    assert p.returncode == 0 and re.search(r"^  paper equations: .*52-56", p.stdout, re.M)
    assert re.search(r"^    sensor2\s+JointSensor input", p.stdout, re.M)
    assert re.search(r"^    gamma_N0\s+required", p.stdout, re.M)
    p = cli("components", "SoftTip3D")
    assert re.search(r"^    spin\s+'viscous'\s+viscous \| free \| locked", p.stdout, re.M)


def test_schema_takes_the_3d_scenario_and_refuses_a_wrong_switch():
    validator = jsonschema.Draft202012Validator(schema_dict())
    import yaml
    data = yaml.safe_load(PAPER_3D.read_text())
    assert not list(validator.iter_errors(data))
    bad = json.loads(json.dumps(data))
    bad["components"]["finger2"]["base_joint"] = "yes"
    assert list(validator.iter_errors(bad))


def test_every_parameter_of_the_3d_types_has_a_plausible_range():
    for type_name in TYPES_3D:
        inst = example(COMPONENT_TYPES[type_name])
        assert inst is not None, type_name
        for par in inst.parameter_list():
            key = plausible.key_of(inst.name, par.name)
            if par.name.startswith(f"{inst.name}.") and key.endswith("q0"):
                continue                                      # captured at t = 0, not a scenario value
            assert plausible.range_of(type_name, key) is not None, (type_name, key)
            low, high, _ = plausible.range_of(type_name, key)
            assert low <= par.value <= high or par.value != par.value, (type_name, key, par.value)
