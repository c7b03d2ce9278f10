"""Bad input gets a clear error naming the file, component, port or parameter."""
import subprocess
import sys

import pytest
import yaml

from blindgrasp.components import InitializationError
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario, ScenarioError


@pytest.fixture
def base(scenario_dir):
    return yaml.safe_load((scenario_dir / "paper_2d.yaml").read_text())


def build(data):
    return prepare(Scenario.from_dict(data, "test.yaml"))


def expect(data, *fragments, exc=ScenarioError):
    with pytest.raises(exc) as err:
        build(data).simulate()
    for f in fragments:
        assert f in str(err.value), str(err.value)
    return str(err.value)


def test_unknown_component_type(base):
    base["components"]["tip1"]["type"] = "SoftTipp"
    expect(base, "test.yaml", "component 'tip1'", "unknown type 'SoftTipp'", "SoftTip")


def test_unknown_port(base):
    base["connections"][0] = ["finger1.tipp", "tip1.frame_a"]
    expect(base, "test.yaml", "connections[1]", "no port 'tipp'", "tip, sensor, torque")


def test_unknown_component_in_connection(base):
    base["connections"][0] = ["finger9.tip", "tip1.frame_a"]
    expect(base, "unknown component 'finger9'")


def test_unconnected_port(base):
    base["connections"] = [c for c in base["connections"] if c != ["tip2.frame_b", "object.surface2"]]
    expect(base, "test.yaml", "unconnected ports", "object.surface2", "tip2.frame_b")


def test_incompatible_ports(base):
    base["connections"][0] = ["finger1.sensor", "tip1.frame_a"]
    expect(base, "JointSensor", "Frame2D")


@pytest.mark.parametrize("component, key, value, fragment", [
    ("finger1", "masses", [0.045, -0.025, 0.015], "'masses[2]' = -0.025"),
    ("tip1", "r", 0.0, "'r' = 0.0"),
    ("tip2", "k", -3e5, "'k' = -300000.0"),
    ("tip2", "k", 0, "'k' = 0.0"),
    ("object", "M", -0.04, "'M' = -0.04"),
    ("object", "I", 0, "'I' = 0.0"),
])
def test_non_physical_parameters(base, component, key, value, fragment):
    base["components"][component][key] = value
    msg = expect(base, "test.yaml", f"component '{component}'", fragment, "expected > 0")
    assert "[" in msg                                   # the unit is named


def test_wrong_length_and_unknown_parameter(base):
    base["components"]["finger1"]["masses"] = [0.045, 0.025]
    expect(base, "'masses' needs 3 values")
    base["components"]["finger1"]["masses"] = [0.045, 0.025, 0.015]
    base["components"]["finger1"]["mass"] = 1
    expect(base, "unknown parameter 'mass'", "accepted:")


def test_schema_errors_name_the_place(base):
    base["simulation"]["stop_time"] = -1
    expect(base, "test.yaml", "simulation.stop_time")
    del base["simulation"]["stop_time"]
    base["simulation"]["stoptime"] = 3
    expect(base, "simulation.stoptime")


def test_impossible_initial_pose(base):
    base["initial"]["values"]["object.x[2]"] = 0.5          # far below the reach of the fingers
    expect(base, "initial conditions tip1.dx, tip2.dx", exc=InitializationError)


def test_initial_spec_must_be_square(base):
    base["initial"]["conditions"] = ["tip1.dx"]
    expect(base, "1 conditions", "2 free states", exc=InitializationError)
    base["initial"]["conditions"] = ["tip1.dx", "tip9.dx"]
    expect(base, "tip9.dx", exc=InitializationError)
    base["initial"]["conditions"] = ["tip1.dx", "tip2.dx"]
    base["initial"]["values"]["finger3.q[1]"] = 0.1
    expect(base, "finger3.q[1]", "no such state", exc=InitializationError)


def test_initial_velocities_must_roll(base):
    base["initial"]["values"]["object.v[2]"] = 0.1          # sliding down along the faces
    expect(base, "tip1.slip", "roll without slip", exc=InitializationError)


def test_contact_loss_stops_and_keeps_samples(base):
    base["components"]["controller"]["f_d"] = 0.05           # too weak a pinch
    base["components"]["object"]["M"] = 0.4                  # for a heavy object
    r = build(base).simulate()
    assert r.status == "contact_lost"
    assert r.message.startswith("contact lost at t = ") and "tip2" in r.message
    t_lost = float(r.message.split("t = ")[1].split(" s")[0])
    assert 0 < r.time[-1] < t_lost <= r.time[-1] + 0.0051
    assert len(r.time) > 1 and (r["f1"][1:] > 0).all()


def test_contact_loss_may_continue(base):
    base["components"]["controller"]["f_d"] = 0.05
    base["components"]["object"]["M"] = 0.4
    base["simulation"]["on_contact_loss"] = "continue"
    base["simulation"]["stop_time"] = 0.2
    r = build(base).simulate()
    assert r.ok and r.time[-1] == pytest.approx(0.2)
    assert "contact lost at t = " in r.message


def test_cli_reports_errors_without_traceback(tmp_path, base):
    base["components"]["tip1"]["r"] = 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(base))
    p = subprocess.run([sys.executable, "-m", "blindgrasp.cli", "run", str(bad), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "bad.yaml" in p.stderr and "component 'tip1'" in p.stderr
    assert "Traceback" not in p.stderr


def test_an_unstable_cosimulation_fails_in_one_line(tmp_path):
    """A communication step 38 times the critical one (paper_2d at 50 ms): the plant's IDAS fails; the
    verdict says when and why in words (SUNDIALS' code named), and none of CasADi's dump of the
    failed call's inputs reaches stderr (solver/quiet.py holds it)."""
    p = subprocess.run([sys.executable, "-m", "blindgrasp", "cosim", "scenarios/paper_2d.yaml", "-o",
                        str(tmp_path / "o"), "--step", "0.05", "--set", "simulation.stop_time=0.3"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 4, p.stderr
    assert "IDAS failed between t = 0.1 s and t = 0.15 s: the error test failed repeatedly" in p.stdout
    assert "(SUNDIALS IDA_ERR_FAIL)" in p.stdout and ".../casadi/" not in p.stdout
    assert "Input 0" not in p.stderr and "Function plant_idas" not in p.stderr, p.stderr
