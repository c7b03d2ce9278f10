"""The controller's knowledge of the plant is bound to the plant's parameters unless given its own.

Issue 6 item 2: `--set components.tip1.r=0.015` alone used to settle at Delta N'_1 = 0.268 because
the controller kept its own copy of the radius; bound, it converges. An own value that differs is
a deliberate mismatch and is reported."""

import numpy as np
import pytest
import yaml

from blindgrasp.components import (BlindGraspController, FreeFrame, ModelError, PlanarFinger,
                                   SoftTip, System)
from blindgrasp.fmu.controller import controller_spec
from blindgrasp.results import read_csv
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

from grasp_claims import check_converged
from cli_inprocess import blindgrasp


@pytest.fixture
def base(scenario_dir):
    return yaml.safe_load((scenario_dir / "paper_2d.yaml").read_text())


def test_knowledge_is_bound_and_appears_once_in_p(paper_2d):
    prepared, _ = paper_2d
    flat, ctrl = prepared.flat, prepared.system.components["controller"]
    radii = ctrl.parameters["radii"]
    assert [p.binding for p in radii] == ["tip1.r", "tip2.r"]
    assert [p.value for p in radii] == [0.010, 0.020]
    assert flat.p_names.count("tip1.r") == 1 and "controller.radii[1]" not in flat.p_names
    assert not any(n.startswith("controller.finger") and not n.startswith("controller.finger1.q0")
                   and not n.startswith("controller.finger2.q0") for n in flat.p_names)
    assert flat.bindings["controller.finger2.lengths[2]"] == "finger2.lengths[2]"
    assert flat.bindings["controller.finger1.base[1]"] == "finger1.base[1]"
    assert flat.bindings["tip1.extent"] == flat.bindings["tip2.extent"] == "object.h"     # the faces' edges
    assert len(flat.bindings) == 2 + (3 * 3 + 2) + (2 * 3 + 2) + 2   # radii; lengths/masses/com per link, base; extents
    # the law still takes every knowledge parameter in its p (the FMU's parameters)
    assert ctrl.law.size1_in(1) == len(ctrl.parameter_list())
    assert flat.parameter("controller.radii[2]") is not None
    assert str(flat.parameter("controller.radii[2]")) == str(flat.parameter("tip2.r"))
    assert prepared.system.mismatches() == [] and flat.mismatches() == []


def _tip_r_claims(r):
    check_converged(r)
    assert abs(r["delta_N1"][-1]) < 1e-3


def test_tip_radius_alone_through_the_cli_converges(tmp_path, scenario_dir):
    out = tmp_path / "run"
    p = blindgrasp("run", scenario_dir / "paper_2d.yaml", "-o", out, "--set", "components.tip1.r=0.015",
                   "--columns", "variables")
    assert p.returncode == 0, p.stderr
    r = read_csv(out / "results.csv")
    _tip_r_claims(r)
    # tip1.r really changed: the contact point lies r_1 - dx_1 from the hemisphere centre
    arm = np.hypot(r["finger1.tip.r[1]"] - r["tip1.contact[1]"], r["finger1.tip.r[2]"] - r["tip1.contact[2]"])
    np.testing.assert_allclose(arm, 0.015 - r["tip1.dx"], rtol=1e-9)


def test_tip_radius_by_name_equals_the_edited_file(paper_2d, base):
    prepared, _ = paper_2d
    r = prepared.simulate({"tip1.r": 0.015})
    _tip_r_claims(r)
    assert r.mismatches == []
    base["components"]["tip1"]["r"] = 0.015
    edited = prepare(Scenario.from_dict(base)).simulate()
    for name in ("object.theta", "finger1.q[3]", "delta_N1", "controller.M_hat"):
        np.testing.assert_allclose(r[name], edited[name], rtol=1e-9, atol=1e-12, err_msg=name)


def test_an_own_radius_is_a_mismatch_and_spoils_the_balance(base):
    base["components"]["controller"]["radii"] = [0.012, 0.020]      # tip1.r is 0.010
    prepared = prepare(Scenario.from_dict(base))
    system, flat = prepared.system, prepared.flat
    assert system.mismatches() == [{"name": "controller.radii[1]", "value": 0.012, "plant": "tip1.r",
                                    "plant_value": 0.010}]
    rows = {row["name"]: row for row in system.parameter_table()}
    assert rows["controller.radii[1]"]["binding"] is None
    assert rows["controller.radii[1]"]["describes"] == "tip1.r" and rows["tip1.r"]["describes"] is None
    assert rows["controller.radii[1]"]["knowledge"] == "own value, tip1.r = 0.01 (mismatch)"
    assert rows["controller.radii[2]"]["knowledge"] == "own value, equal to tip2.r"   # equal: no mismatch
    assert rows["controller.finger1.lengths[1]"]["knowledge"] == "bound to finger1.lengths[1]"
    assert "controller.radii[1]" in flat.p_names and "controller.radii[2]" in flat.p_names
    r = prepared.simulate()
    assert [m["name"] for m in r.mismatches] == ["controller.radii[1]"]
    assert abs(r["delta_N1"][-1]) > 0.05                              # the mismatch shows in the balance
    # judged with the values run: bring the plant to the controller's value and it is gone
    assert prepared.simulate({"tip1.r": 0.012}).mismatches == []


def test_an_own_finger_model_is_a_mismatch_only_where_given(base):
    base["components"]["controller"]["finger1"] = {"lengths": [0.070, 0.039, 0.026]}
    system = prepare(Scenario.from_dict(base)).system
    assert system.mismatches() == [{"name": "controller.finger1.lengths[1]", "value": 0.070,
                                    "plant": "finger1.lengths[1]", "plant_value": 0.065}]
    ctrl = system.components["controller"]
    assert [p.binding for p in ctrl.parameters["finger1.masses"]] == [f"finger1.masses[{k}]" for k in (1, 2, 3)]
    base["components"]["controller"]["finger1"] = {"length": [0.07, 0.039, 0.026]}
    with pytest.raises(Exception, match="lengths, masses, com, base"):
        prepare(Scenario.from_dict(base))


def test_bound_and_unknown_names_are_clear_errors(paper_2d):
    prepared, _ = paper_2d
    with pytest.raises(ModelError, match=r"'controller.radii\[1\]' is bound to 'tip1.r'.*set 'tip1.r'"):
        prepared.simulate({"controller.radii[1]": 0.015})
    with pytest.raises(ModelError, match="unknown parameter 'tip1.radius'; did you mean tip1.r"):
        prepared.simulate({"tip1.radius": 0.015})
    with pytest.raises(ModelError, match=r"'controller.finger1.lengths' is bound to 'finger1.lengths'.*set 'finger1.lengths'"):
        prepared.simulate({"controller.finger1.lengths": [0.07, 0.039, 0.026]})
    with pytest.raises(ModelError, match="captured from the initial state"):
        prepared.simulate({"controller.finger2.q0[1]": 0.0})
    with pytest.raises(ModelError, match="expected 3 values, got 2"):
        prepared.simulate({"finger1.lengths": [0.07, 0.039]})
    with pytest.raises(ModelError, match="expected 54 values"):
        prepared.simulate(np.zeros(3))


def test_the_fmu_parameters_follow_the_binding(base):
    base["components"]["tip1"]["r"] = 0.015
    base["components"]["finger2"]["lengths"] = [0.065, 0.060]
    ctrl = Scenario.from_dict(base).build().components["controller"]
    start = {v.name: v.start for v in controller_spec(ctrl).parameters}
    assert (start["radii[1]"], start["radii[2]"], start["finger2.lengths[2]"]) == (0.015, 0.020, 0.060)


def test_a_tip_radius_with_nothing_to_bind_to_is_an_error():
    s = System("rig")
    fingers = [s.add(PlanarFinger(f"f{i}", [0.1, 0.1], [0.1, 0.1], [1e-4, 1e-4])) for i in (1, 2)]
    ctrl = s.add(BlindGraspController("ctrl", fingers, f_d=1.0, c=[0.01, 0.01], gamma_M=0.01,
                                      gamma_N=[0.001, 0.001]))
    for i, f in enumerate(fingers, start=1):
        s.add(FreeFrame(f"end{i}"))
        s.connect(f["tip"], f"end{i}.frame")
        s.connect(f["sensor"], ctrl[f"sensor{i}"])
        s.connect(ctrl[f"torque{i}"], f["torque"])
    with pytest.raises(ModelError, match=r"'ctrl.radii\[1\]' .* has no value.*give it a value of its own"):
        s.flatten()


def test_bindings_are_resolved_whatever_the_order_of_building():
    """Tips connected before or after the controller is added: the same binding."""
    def build(controller_first):
        s = System("order")
        f1 = s.add(PlanarFinger("f1", [0.1, 0.1], [0.1, 0.1], [1e-4, 1e-4]))
        f2 = s.add(PlanarFinger("f2", [0.1, 0.1], [0.1, 0.1], [1e-4, 1e-4], base=(0.06, 0), handedness=-1))
        make = lambda: s.add(BlindGraspController("c", [f1, f2], f_d=1.0, c=[0.01, 0.01], gamma_M=0.01,
                                                  gamma_N=[0.001, 0.001]))
        ctrl = make() if controller_first else None
        s.add(SoftTip("t1", r=0.011, k=1e5, c=100))
        s.add(SoftTip("t2", r=0.021, k=1e5, c=100))
        s.connect("f1.tip", "t1.frame_a")
        s.connect("f2.tip", "t2.frame_a")
        return ctrl or make()
    for first in (True, False):
        assert [(p.binding, p.value) for p in build(first).parameters["radii"]] == [("t1.r", 0.011),
                                                                                  ("t2.r", 0.021)]
