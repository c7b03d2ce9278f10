"""Co-simulation with Coulomb tips: the plant slave carries the contact modes across communication steps.

paper_2d_friction with mu_s = mu_k = 0.8 on both tips over 40 ms: both tips start in slip, tip 1
sticks at 3.57 ms, slips again at 3.87 ms and sticks at 8.59 ms, tip 2 sticks at 5.22 ms, and tip 1
slips once more from 26.8 to 31.8 ms (monolithic r.events: six switches). Inside each communication
step the plant slave integrates with IDA's root finding on the indicators, switches at the located
crossing (Hybrid.switch) and goes on to the step's end; the discrete states are states, so the modes
persist into the next step.

Zero-order hold (Gauss-Seidel, plant first): the held torques are off by O(h) over a step, so the
states at the communication points converge at first order; h = 2.5e-4, 1.25e-4, 6.25e-5 s
(below the 1.3 ms stability limit of the sampled loop; at 5e-4 s the slipping start already loses
tip 1, measured). A stick -> slip switch under the hold happens where the controller's new torque
jumps the stick force out of the friction cone, i.e. at a communication point: its time is off by
up to a step or two, shrinking with h. The Jacobian coupling (u = u_k + du/dx (x - x_k) inside the
step, cosim/coupling.py) keeps the torque continuous, so the crossings are located inside the steps
and its error is second order; it runs at 4, 2 and 1 ms.
"""
import numpy as np
import pytest

from blindgrasp.cosim import CosimError, FmuSlave, GaussSeidel, PlantSlave, controller_connections
from blindgrasp.cosim.coupling import JacobianCoupling
from blindgrasp.fmu.controller import export_controller
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario

MU = 0.8
T_END = 0.04
GRID = 6.25e-5                 # monolithic output interval = the finest communication step
ZOH_STEPS = [2.5e-4, 1.25e-4, 6.25e-5]
JACOBIAN_STEPS = [4e-3, 2e-3, 1e-3]
COMPARED = ["finger1.q[1]", "finger1.q[2]", "finger1.q[3]", "finger2.q[1]", "finger2.q[2]", "object.theta",
            "object.x[1]", "object.x[2]"]
SWITCHES = [("tip1", "slip", "stick"), ("tip1", "stick", "slip"), ("tip2", "slip", "stick"),
            ("tip1", "slip", "stick"), ("tip1", "stick", "slip"), ("tip1", "slip", "stick")]


def _overrides():
    return [f"simulation.stop_time={T_END}", f"simulation.output_interval={GRID}"] + \
        [f"components.{tip}.{mu}={MU}" for tip in ("tip1", "tip2") for mu in ("mu_s", "mu_k")]


@pytest.fixture(scope="module")
def scenario(scenario_dir):
    return Scenario.load(scenario_dir / "paper_2d_friction.yaml", _overrides())


@pytest.fixture(scope="module")
def monolithic(scenario):
    r = prepare(scenario).simulate()
    assert r.ok, r.message
    assert [(e["component"], e["before"], e["after"]) for e in r.events] == SWITCHES
    return r


@pytest.fixture(scope="module")
def plant(scenario):
    return PlantSlave(scenario.problem(), observe=["tip1.f", "tip1.lambda"])


@pytest.fixture(scope="module")
def runs(scenario, plant, tmp_path_factory):
    """run(coupling, h) -> the Gauss-Seidel co-simulation with the exported controller FMU (FMI 2)."""
    fmu = export_controller(scenario.problem(), tmp_path_factory.mktemp("coulomb_fmu") / "controller.fmu", 2)
    connections = controller_connections(scenario.build())
    cache = {}

    def run(coupling, h):
        if (coupling, h) not in cache:
            controller = FmuSlave(fmu, "controller")
            master = GaussSeidel([plant, controller], connections, h, order=["plant", "controller"])
            jc = JacobianCoupling(plant, controller, master.connections) if coupling == "jacobian" else None
            try:
                r = master.run(T_END)
            finally:
                if jc is not None:
                    jc.detach()
            assert r.ok, r.message
            cache[coupling, h] = r
        return cache[coupling, h]
    return run


def _error(r, monolithic) -> float:
    k = np.rint(r.time / GRID).astype(int)
    assert np.allclose(monolithic.time[k], r.time, atol=1e-12)
    return max(float(np.max(np.abs(r[n] - monolithic[n][k]))) for n in COMPARED)


def _time_errors(r, monolithic) -> np.ndarray:
    assert [(e["component"], e["before"], e["after"]) for e in r.events] == SWITCHES
    return np.abs(np.array([e["time"] for e in r.events]) - [e["time"] for e in monolithic.events])


def test_zero_order_hold_converges_at_first_order(runs, monolithic):
    errors = [_error(runs("zoh", h), monolithic) for h in ZOH_STEPS]
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    # first order: halving h halves the error (measured 2.10, 2.05; 1.6e-3 .. 3.8e-4 rad, m)
    assert all(1.6 < q < 2.6 for q in ratios), (errors, ratios)
    assert errors[-1] < 1e-3, errors


def test_zero_order_hold_switches_like_the_monolithic_run(runs, monolithic):
    """The same six switches at every step; their times approach the monolithic ones as h shrinks."""
    dt = [_time_errors(runs("zoh", h), monolithic) for h in ZOH_STEPS]
    worst = [float(d.max()) for d in dt]
    assert worst[0] > worst[1] > worst[2], worst
    # a switch under the hold is off by the step's torque error: within 3 steps (measured 1.8 h and
    # 1.4 h at the second slip episode's ends, 26.8 and 31.8 ms; the others within 0.6 h)
    assert worst[-1] < 3 * ZOH_STEPS[-1], worst
    r = runs("zoh", ZOH_STEPS[-1])
    for e in r.events:
        assert e["slave"] == "plant" and e["why"]
        assert {"f", "slip", "lambda_before", "lambda_after", "slip_dir_before", "slip_dir_after"} <= set(e)
    assert all(a["time"] <= b["time"] for a, b in zip(r.events, r.events[1:]))


def test_modes_persist_across_communication_steps(runs, monolithic):
    """tip K.slip_dir at every communication point is the monolithic run's, except within two
    steps of a switch (the ZOH moves the switches by up to that): the modes are not reset per step."""
    h = ZOH_STEPS[-1]
    r = runs("zoh", h)
    k = np.rint(r.time / GRID).astype(int)
    switch_times = np.array([e["time"] for e in monolithic.events])
    away = np.array([np.min(np.abs(switch_times - t)) > 2 * h for t in r.time])
    for tip in ("tip1", "tip2"):
        mono = monolithic[f"{tip}.slip_dir"][k]
        assert np.array_equal(r[f"{tip}.slip_dir"][away], mono[away]), tip
        assert set(np.unique(mono)) > {0.0}               # it does slip and stick in the window
    # the cone holds wherever tip 1 sticks, but at the communication point where the controller's new
    # torque (recorded with it) pushes the stick force out of it: that step starts with the switch
    stuck = r["tip1.slip_dir"] == 0
    outside = stuck & (np.abs(r["tip1.lambda"]) > MU * r["tip1.f"] + 1e-9)
    jumps = [e["time"] for e in r.events if e["component"] == "tip1" and e["after"] == "slip"]
    assert np.count_nonzero(stuck) > len(r.time) / 2
    assert np.allclose(r.time[outside], jumps, rtol=0, atol=1e-12), (r.time[outside], jumps)


def test_jacobian_coupling_locates_the_switches_inside_the_steps(runs, monolithic):
    errors = [_error(runs("jacobian", h), monolithic) for h in JACOBIAN_STEPS]
    # at least first order, in fact about second (measured 6.4e-5, 1.6e-5, 2.1e-6)
    assert errors[0] > 3 * errors[1] > 9 * errors[2], errors
    assert errors[-1] < 1e-5, errors
    # the torque is continuous across the communication points: the crossings are located where the
    # co-simulated states cross, within the state error's share of time (measured 6.8e-7 s at 1 ms)
    assert float(_time_errors(runs("jacobian", JACOBIAN_STEPS[-1]), monolithic).max()) < 1e-5


def test_limex_refuses_coulomb_tips(scenario):
    with pytest.raises(CosimError, match=r"method 'limex' runs rolling contacts only; tip1, tip2 .*'idas'"):
        PlantSlave(scenario.problem(), method="limex")
