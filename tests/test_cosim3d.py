"""The 3-D grasp co-simulated (Sec. VI; issue 17, "3-D co-simulation"): the controller FMU of
scenarios/paper_3d_card.yaml (BlindGraspController3D, eqs. 52-56) against the 3-D plant (SpatialFinger,
SoftTip3D, RigidObject3D) as the IDAS plant slave and as a Model Exchange plant FMU.

Physics (docs/cosim-3d.md):
- a zero-order hold over the step h is a first-order method: the error in the object's orientation and
  in the contact forces halves with h (ratio 2 up to the second-order remainder: 1.6 ... 2.5);
- the loop's limiting mode is not the held damping term of 2-D but an oscillation of the law's position
  feedback: the mass estimate of eq. (53), a stiffness g^2/(4 gamma_M) on the tips' summed height
  (omega ~ 1490 rad/s, omega ~ gamma_M^-1/2), damped at |Re| ~ 146 1/s. Held over a step it acts about
  h/2 late (ZOH; Jacobi's one-step delay: 3h/2), i.e. adds the damping -omega^2 h/2 to the mode's
  2 |Re|: unstable once omega^2 h/(4 |Re|) > 1 (ZOH) or > 1/3 (delay). The co-simulation must lose the
  grasp 20 % above the critical step and keep it 20 % below.
"""
import json

import numpy as np
import pytest

from blindgrasp.cli import main
from blindgrasp.cosim import ALGORITHMS, FmuSlave, GaussSeidel, MeSlave, PlantSlave, controller_connections
from blindgrasp.cosim.stability import LoopModel, check
from blindgrasp.fmu.controller import export_controller
from blindgrasp.fmu.plant_export import export_plant
from blindgrasp.results import read_csv
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

T_CONV = 0.1                       # horizon of the convergence runs [s]: the start's transient, the largest errors
GRID = 1e-3                        # their common samples [s]
STEPS = [2e-4, 1e-4, 5e-5]         # below the critical step (0.26 ms)
T_FAIL = 0.5                       # horizon of the runs either side of the critical step [s] (1.2 h_c: lost at ~0.25 s)
QUAT = [f"object.quat[{k}]" for k in range(1, 5)]


@pytest.fixture(scope="module")
def card(scenario_dir):
    return scenario_dir / "paper_3d_card.yaml"


@pytest.fixture(scope="module")
def problem(card):
    return Scenario.load(card, [f"simulation.stop_time={T_FAIL}", f"simulation.output_interval={GRID}"]).problem()


@pytest.fixture(scope="module")
def monolithic(card):
    sc = Scenario.load(card, [f"simulation.stop_time={T_CONV}", f"simulation.output_interval={GRID}"])
    r = prepare(sc).simulate()
    assert r.ok, r.message
    return {"quat": np.array([r[n] for n in QUAT]), "theta": r["theta"], "tip1.f": r["f1"], "tip2.f": r["f2"]}


@pytest.fixture(scope="module")
def controller(problem, tmp_path_factory):
    return export_controller(problem, tmp_path_factory.mktemp("cosim3d") / "controller.fmu", 2)


@pytest.fixture(scope="module")
def loop(problem, controller):
    """run(h, t_end, algorithm): the IDAS plant slave (one, reset by each run) and the controller FMU."""
    plant = PlantSlave(problem, observe=["tip1.f", "tip2.f"])
    connections = controller_connections(problem.build())
    cache = {}

    def run(h, t_end, algorithm="gauss-seidel"):
        key = (h, t_end, algorithm)
        if key not in cache:
            cache[key] = ALGORITHMS[algorithm]([plant, FmuSlave(controller, "controller")], connections, h).run(t_end)
        return cache[key]
    return run


def unit(q):
    return q / np.linalg.norm(q, axis=0)


def errors(result, reference, h):
    """Largest |co-simulation - monolithic| on the common grid: the unit quaternion (its largest component
    error: the object's orientation; R is built from q/|q|, so an integrator's drift of |q| is no error)
    and the normal forces."""
    s = int(round(GRID / h))
    q = unit(np.array([result[n][::s] for n in QUAT]))
    n = q.shape[1]
    return {"orientation": np.max(np.abs(q - unit(reference["quat"][:, :n]))),
            **{f: np.max(np.abs(result[f][::s] - reference[f][:n])) for f in ("tip1.f", "tip2.f")}}


# ---------------------------------------------------------------- zero-order hold: first order


def test_zero_order_hold_converges_at_first_order(loop, monolithic):
    errs = []
    for h in STEPS:
        r = loop(h, T_CONV)
        assert r.ok, r.message
        assert np.all(r["tip1.f"][1:] > 0) and np.all(r["tip2.f"][1:] > 0)      # contact kept (f_i > 0, t > 0)
        errs.append(errors(r, monolithic, h))
    for coarse, fine in zip(errs, errs[1:]):
        for name in coarse:
            assert 1.6 <= coarse[name] / fine[name] <= 2.5, (name, coarse[name], fine[name])
    # and small against what they measure: the card turns by ~0.2 rad, f_i ~ 3e-3 N in the transient
    assert errs[-1]["orientation"] < 3e-5 and errs[-1]["tip1.f"] < 3e-6


# ---------------------------------------------------------------- the critical step


@pytest.fixture(scope="module")
def model(problem):
    return LoopModel(problem)


def test_critical_step_is_the_mass_estimators_held_stiffness(problem, model):
    """The limiting mode: the oscillation set by gamma_M (d ln omega / d ln gamma_M = -1/2), at the
    predicted limit omega^2 h_c/(4|Re|) = 1 (ZOH) and 1/3 (one-step delay)."""
    gs, jac = check(problem, 2e-4, "gauss-seidel", model), check(problem, 2e-4, "jacobi", model)
    for rep, limit in ((gs, 1.0), (jac, 1 / 3)):
        m = rep.mode
        assert m.oscillatory and m.term == "controller.gamma_M", rep.message
        assert m.sensitivity == pytest.approx(-0.5, abs=0.05)
        assert m.omega == pytest.approx(1490, rel=0.02) and m.pole == pytest.approx(-146, rel=0.02)
        assert m.held_ratio(rep.critical_step) == pytest.approx(limit, rel=0.03)
        assert "gamma_M" in rep.message and "oscillation" in rep.message
    assert 2.5e-4 < gs.critical_step < 2.7e-4 and gs.stable
    assert gs.critical_step / jac.critical_step == pytest.approx(3.0, rel=0.03)      # 3h/2 late against h/2
    assert not jac.stable and "UNSTABLE" in jac.message


def test_twenty_percent_above_the_critical_step_loses_the_grasp(problem, model, loop):
    h_c = check(problem, 1e-4, "gauss-seidel", model).critical_step
    below, above = loop(0.8 * h_c, T_FAIL), loop(1.2 * h_c, T_FAIL)
    assert below.ok, below.message
    assert np.all(below["tip1.f"][1:] > 0) and np.all(below["tip2.f"][1:] > 0)
    assert above.status == "contact_lost", above.message
    lo, hi = check(problem, 0.8 * h_c, "gauss-seidel", model), check(problem, 1.2 * h_c, "gauss-seidel", model)
    assert lo.stable and lo.spectral_radius <= 1 and not hi.stable and hi.spectral_radius > 1


def test_quaternion_norm_is_no_sampling_mode(model):
    """R is built from q/|q|: the quaternion's norm is a neutral direction (continuous eigenvalue 0
    to roundoff). Its e^{0 h} = 1 must not count as a mode at rho = 1 (it made the critical step of
    paper_3d's rest state 1.9e-5 s, the same for both algorithms): rho < 1 well below h_c."""
    for h in (1e-6, 1e-5, 1e-4):
        assert model.radius(h, "gauss-seidel") < 1.0


# ---------------------------------------------------------------- the plant as an FMU


@pytest.fixture(scope="module")
def plant_me(problem, tmp_path_factory):
    return export_plant(problem, tmp_path_factory.mktemp("plant3d") / "plant_me.fmu", 2, "me")


def test_model_exchange_plant_fmu_closes_the_same_loop(problem, plant_me, controller, loop, monolithic):
    """The 3-D plant's ODE form (z eliminated from the affine g, fmu/plant.py) as an ME FMU, integrated
    by CVode in the master: the IDAS plant slave's co-simulated trajectory at the same step, to a
    small part of the hold's own error (both against the monolithic run)."""
    fmu = plant_me
    h = 1e-4
    connections = controller_connections(problem.build())
    r = GaussSeidel([MeSlave(fmu, "plant", rtol=1e-9), FmuSlave(controller, "controller")], connections, h).run(T_CONV)
    assert r.ok, r.message
    assert np.all(r["tip1.f"][1:] > 0) and np.all(r["tip2.f"][1:] > 0)
    slave = loop(h, T_CONV)
    fmu_err, zoh_err = errors(r, monolithic, h), errors(slave, monolithic, h)
    s = int(round(GRID / h))
    apart = {"orientation": np.max(np.abs(unit(np.array([r[n][::s] for n in QUAT]))
                                          - unit(np.array([slave[n][::s] for n in QUAT])))),
             **{f: np.max(np.abs(r[f][::s] - slave[f][::s])) for f in ("tip1.f", "tip2.f")}}
    for name in apart:
        assert apart[name] < 0.1 * zoh_err[name], (name, apart[name], zoh_err[name])
        assert fmu_err[name] == pytest.approx(zoh_err[name], rel=0.1)


# ---------------------------------------------------------------- the command line


def test_cli_cosim_compare_writes_the_3d_run(card, tmp_path, capsys):
    out, mono_out = tmp_path / "cosim", tmp_path / "run"
    sets = ["--set", "simulation.stop_time=0.05"]
    code = main(["cosim", str(card), "--step", "1e-4", "--compare", *sets, "-o", str(out)])
    assert code in (0, 1), capsys.readouterr()                 # judged: 0.05 s does not settle
    assert main(["run", str(card), *sets, "-o", str(mono_out)]) in (0, 1)
    printed = capsys.readouterr().out
    assert "h = 0.0001 s, gauss-seidel, zoh, controller FMI 2: 500 steps" in printed
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header == (mono_out / "results.csv").read_text().splitlines()[0]    # the columns of `run`, in order
    co, mono = read_csv(out / "results.csv"), read_csv(mono_out / "results.csv")
    for name in ("theta", "psi", "f1", "lambdaY1", "lambdaZ2", "delta_N0", "S_Z", "W", "passivity_residual"):
        assert np.all(np.isfinite(co[name])), name
    assert np.abs(co["theta"] - mono["theta"]).max() < 1e-5
    summary = json.loads((out / "summary.json").read_text())
    assert summary["contact_kept"] and summary["solver"]["kind"] == "co-simulation"
    assert summary["stability"]["stable"] and 2.5e-4 < summary["stability"]["critical_step"] < 2.7e-4
    assert {"theta", "psi", "f1", "f2", "lambdaY1", "lambdaZ1"} <= set(summary["compare"])
    assert summary["compare"]["f1"] < 1e-5


def test_cli_cosim_beyond_the_critical_step_warns_and_strict_refuses(card, tmp_path, capsys):
    sets = ["--set", "simulation.stop_time=0.02"]
    assert main(["cosim", str(card), "--step", "4e-4", *sets, "-o", str(tmp_path / "a")]) in (0, 1, 3)
    assert "warning   gauss-seidel at h = 0.0004 s: UNSTABLE" in capsys.readouterr().out
    assert main(["cosim", str(card), "--step", "4e-4", "--strict", *sets, "-o", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "--strict: gauss-seidel at h = 0.0004 s: UNSTABLE" in err and "gamma_M" in err
    assert not (tmp_path / "b" / "results.csv").exists()


def test_cli_cosim_with_the_plant_fmu_by_path(card, problem, plant_me, controller, tmp_path, capsys):
    """A scenario whose cosimulation: section names the 3-D plant FMU (ME) and the exported controller
    runs from the CLI as the same slaves do through the Python API (to roundoff: the same FMUs, CVode at
    the ME slave's default tolerance). The FMU outputs the pose (joint angles, object.x, object.quat)
    and the normal forces, not every state, so results.csv holds those (summary.json says why)."""
    import shutil
    import yaml

    h, t_end = 1e-4, 0.02
    shutil.copy(plant_me, tmp_path / "plant.fmu")
    pairs = [list(c) for c in controller_connections(problem.build(), "plant", "controller")]
    doc = {"extends": str(card), "simulation": {"stop_time": t_end, "output_interval": h},
           "cosimulation": {"slaves": {"plant": {"fmu": "plant.fmu", "interface": "me"},
                                       "controller": {"from": "controller"}},
                            "connections": pairs, "step": h}}
    path = tmp_path / "card_fmu.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["cosim", str(path), "-o", str(tmp_path / "out")]) in (0, 1), capsys.readouterr()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["diagnostics"].startswith("not evaluated: the co-simulation records no") and summary["contact_kept"]
    cols = read_csv(tmp_path / "out" / "results.csv")
    api = GaussSeidel([MeSlave(plant_me, "plant"), FmuSlave(controller, "controller")],
                      [tuple(c) for c in pairs], h).run(t_end)
    np.testing.assert_allclose(cols["time"], api.time, rtol=0, atol=1e-12)
    for n in QUAT + ["finger1.q[2]", "finger2.q[1]", "object.x[2]", "tip1.f", "tip2.f"]:
        np.testing.assert_allclose(cols[n], api[n], rtol=1e-12, atol=1e-15, err_msg=n)
    assert np.all(cols["tip1.f"][1:] > 0) and np.all(cols["tip2.f"][1:] > 0)
