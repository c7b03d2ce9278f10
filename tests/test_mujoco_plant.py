"""The exported controller FMU drives a MuJoCo plant (issue 18): cosim/mujoco_plant.py.

Physics asserted (paper_2d, the controller FMU at h = 2.5e-4 s, Gauss-Seidel):
- the MuJoCo loop keeps both tips in contact for the 6 s horizon, M_hat converges to the object's mass
  within 1 % (the adaptation of eq. 19 settles where the object is held: a mass error of 1 % is 0.004 N
  of unbalanced weight, which the law cannot keep with the object at rest);
- the final normal forces are within 5 % of the IDAS plant's (the same law, the same statics; MuJoCo's
  contact is the tip law's tangent at f_d, so the rest geometry agrees to the penetration);
- halving MuJoCo's step changes the forces at rest (2 s) by less than their gap to IDAS: the difference
  is the contact model, not the integration;
- the sampled loop's stability limit from mjd_transitionFD: in the grasp (from MuJoCo's rest state,
  the law's q_i(0) those of t = 0) the loop holds at 0.8 of the critical step and loses contact at 1.2,
  Gauss-Seidel and Jacobi; the limiting mode is the law's damping held on finger 1's distal joint.
"""
import numpy as np
import pytest

import mujoco                            # a test dependency (the [test] extra: mujoco-core)

from blindgrasp.cosim import FmuSlave, FunctionSlave, GaussSeidel, Jacobi, controller_connections
from blindgrasp.cosim.mujoco_plant import IMPEDANCE, MujocoSlave, _normal_R, mujoco_plant
from blindgrasp.cosim.mujoco_stability import MujocoLoopModel
from blindgrasp.cosim.stability import check
from blindgrasp.cosim_report import controller_fmu, monolithic_columns
from blindgrasp.fmu.controller import controller_of
from blindgrasp.mujoco_report import measured_forces
from blindgrasp.scenario import Scenario
from blindgrasp.solver import prepare
from blindgrasp.solver.initialize import consistent_state

H = 2.5e-4
T_REST = 2.0        # [s] the MuJoCo loop's grasp at rest (test_halving_mujoco_step_...)


@pytest.fixture(scope="module")
def problem(scenario_dir):
    return Scenario.load(scenario_dir / "paper_2d.yaml").problem()


@pytest.fixture(scope="module")
def prepared(problem):
    return prepare(problem)


@pytest.fixture(scope="module")
def monolithic(prepared):
    return prepared.simulate()


def cosim_mujoco(problem, prepared, h=H, max_step=5e-5, t_end=None):
    plant = MujocoSlave(problem, h, max_step=max_step)
    ctrl = FmuSlave(controller_fmu(problem, 2), "controller")
    system = problem.build()
    pairs = controller_connections(system, "plant", controller_of(system).name)
    co = GaussSeidel([plant, ctrl], pairs, h, order=["plant", "controller"]).run(t_end or problem.stop_time)
    p = consistent_state(prepared.flat, prepared.flat.p_vector(None), problem.initial)[2]
    return measured_forces(prepared, co, monolithic_columns(prepared, co, p)), co


@pytest.fixture(scope="module")
def mujoco_run(problem, prepared):
    return cosim_mujoco(problem, prepared)


def test_model_is_tuned_to_the_tip_law(problem):
    """Static stiffness k imp / R of each pair = 2 sqrt(k f_d), damping = c dx_d, read back from MuJoCo."""
    plant = mujoco_plant(problem, H)
    model = mujoco.MjModel.from_xml_string(plant.xml)
    data = mujoco.MjData(model)
    for tip in plant.tips:
        R = _normal_R(model, data, plant, tip)
        con = next(data.contact[i] for i in range(data.ncon) if data.contact[i].geom1 == model.geom(tip.tip).id)
        K, B, imp, _ = data.efc_KBIP[con.efc_address]
        assert imp == pytest.approx(IMPEDANCE)
        assert K * imp / R == pytest.approx(2 * np.sqrt(3e5 * 1.0), rel=1e-9)         # paper_2d: k = 3e5, f_d = 1
        assert B * (1 - imp) / R == pytest.approx({"tip1": 1000.0, "tip2": 500.0}[tip.tip] * np.sqrt(1 / 3e5), rel=1e-9)
        # the tangent of f = k dx^2 at f_d is zero at dx_d / 2: the sphere is that much smaller
        assert tip.r - tip.radius == pytest.approx(0.5 * np.sqrt(1 / 3e5), rel=1e-12)


def test_mujoco_loop_holds_the_object(mujoco_run, monolithic, problem):
    result, co = mujoco_run
    assert co.status == "ok", co.message
    t = np.asarray(result.time)
    assert t[-1] == pytest.approx(problem.stop_time)
    later = t > result.info["contact_from"]
    assert result.info["contact_from"] < 0.01                # the gap of dx_d / 2 closes within the approach
    for k in (1, 2):
        assert np.min(result[f"f{k}"][later]) > 0.5          # both tips press for the rest of the horizon
    M = 0.040
    assert abs(result["controller.M_hat"][-1] - M) < 0.01 * M
    for k in (1, 2):
        mine, ref = result[f"f{k}"][-1], monolithic[f"tip{k}.f"][-1]
        assert abs(mine - ref) < 0.05 * ref, (k, mine, ref)
    # the forces are MuJoCo's, not our law evaluated on MuJoCo's states: they satisfy the statics of
    # the object (weight carried by the two contact forces) to MuJoCo's residual creep
    F = sum(np.array([result[f"tip{k}.force[1]"][-1], result[f"tip{k}.force[2]"][-1]]) for k in (1, 2))
    assert np.allclose(F, [0.0, M * 9.81], atol=1e-3 * M * 9.81)   # sum of forces on the fingers = weight


def test_halving_mujoco_step_changes_less_than_the_gap_to_idas(mujoco_run, problem, prepared, monolithic):
    """At T_REST, where the grasp is at rest (the gaps to IDAS are the final ones to 1 %: 5.55e-4 and
    8.35e-3 N against 5.50e-4 and 8.34e-3 at 6 s), so that the finer run stops there."""
    fine, _ = cosim_mujoco(problem, prepared, max_step=2.5e-5, t_end=T_REST)
    base, _ = mujoco_run
    i, j = (int(np.argmin(np.abs(np.asarray(r.time) - T_REST))) for r in (base, monolithic))
    assert fine.time[-1] == pytest.approx(T_REST) and base.time[i] == pytest.approx(T_REST)
    for k in (1, 2):
        gap = abs(base[f"f{k}"][i] - monolithic[f"tip{k}.f"][j])
        change = abs(fine[f"f{k}"][-1] - base[f"f{k}"][i])
        assert change < gap, (k, change, gap)
        assert gap == pytest.approx(abs(base[f"f{k}"][-1] - monolithic[f"tip{k}.f"][-1]), rel=0.05)   # at rest
    gap = abs(base["theta"][i] - monolithic["theta"][j])
    assert abs(fine["theta"][-1] - base["theta"][i]) < gap


class _CapturedAtStart(FunctionSlave):
    """The controller's law (the FMU's function) with q_i(0) fixed to those of t = 0, whatever the
    plant's state at initialisation: the loop starts in the grasp, its adaptation as after a run."""

    def __init__(self, law, c0):
        super().__init__(law.name, law.fn, law.inputs, law.outputs, law.p, law._captured_from)
        self.c0 = c0

    def exit_initialization(self):
        super().exit_initialization()
        self.c = self.c0.copy()
        self._u = None


@pytest.fixture(scope="module")
def loop_model(problem):
    return MujocoLoopModel(problem)


@pytest.mark.parametrize("algorithm, master, limit", [("gauss-seidel", GaussSeidel, 2.0), ("jacobi", Jacobi, 1.0)])
def test_stability_limit_of_the_mujoco_plant(problem, loop_model, algorithm, master, limit):
    report = check(problem, H, algorithm, loop_model)
    h_c = report.critical_step
    # the held damping on finger 1's distal joint: c h_c / I_eff at the single-joint limit (2 or 1), within
    # the 10 % the other joints' coupling moves it (our DAE: 1.315 ms and 0.657 ms)
    assert report.mode.chi(h_c) == pytest.approx(limit, rel=0.1)
    assert report.mode.state == "finger1.qd[3]"
    system = problem.build()
    ctrl = controller_of(system)
    law = FunctionSlave.from_controller(ctrl)
    c0 = (loop_model.C @ loop_model.x0)[law._captured_from]
    pairs = controller_connections(system, "plant", ctrl.name)
    ends = {}
    for factor in (0.8, 1.2):
        h = factor * h_c
        plant = MujocoSlave(problem, h, start=loop_model.x_lin)
        ends[factor] = master([plant, _CapturedAtStart(law, c0)], pairs, h, order=["plant", "controller"]).run(0.5)
    held, lost = ends[0.8], ends[1.2]
    assert held.status == "ok", held.message
    assert abs(held["tip1.f"][-1] - held["tip1.f"][0]) < 0.05 * held["tip1.f"][0]   # stays at rest
    assert lost.status == "contact_lost", lost.message


def test_cosim_command_with_the_mujoco_plant(scenario_dir, tmp_path, capsys):
    """`blindgrasp cosim --plant mujoco --compare` writes our outputs with MuJoCo's forces, and
    `blindgrasp stability --plant mujoco` reports MuJoCo's critical step (exit 1 beyond it)."""
    import json

    from blindgrasp.cli import main
    out = tmp_path / "mj"
    code = main(["cosim", str(scenario_dir / "paper_2d.yaml"), "-o", str(out), "--plant", "mujoco", "--compare", "-q",
                 "--columns", "variables", "--set", "simulation.stop_time=0.3"])
    text = capsys.readouterr().out
    assert "plant MuJoCo" in text
    summary = json.loads((out / "summary.json").read_text())
    assert code in (0, 1) and summary["contact_kept"], summary["reason"]     # 0.3 s: kept, not yet settled
    assert summary["solver"]["plant"] == "mujoco"
    assert 0 < summary["contact_from"] < 0.01
    assert {"results.csv", "compare.csv", "compare.png", "plants.png"} <= set(summary["files"])
    header = (out / "results.csv").read_text().splitlines()[0]
    assert '"tip1.slip"' in header and '"delta_f1"' in header
    assert main(["stability", str(scenario_dir / "paper_2d.yaml"), "--plant", "mujoco", "--step", "2e-3",
                 "--algorithm", "gauss-seidel"]) == 1
    assert "critical step" in capsys.readouterr().out


def test_mujoco_plant_refuses_what_it_cannot_build(scenario_dir, tmp_path, capsys):
    """A 3-D plant and the Jacobian coupling are refused (exit 2), naming what and why."""
    from blindgrasp.cli import main
    assert main(["cosim", str(scenario_dir / "paper_3d.yaml"), "-o", str(tmp_path / "a"), "--plant", "mujoco",
                 "-q"]) == 2
    err = capsys.readouterr().err
    assert "cosimulation.slaves.plant" in err and "finger1 (SpatialFinger)" in err and "RigidObject3D" in err
    assert main(["cosim", str(scenario_dir / "paper_2d.yaml"), "-o", str(tmp_path / "b"), "--plant", "mujoco",
                 "--coupling", "jacobian", "-q"]) == 2
    assert "cosimulation.coupling" in capsys.readouterr().err
