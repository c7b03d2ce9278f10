"""Model Exchange made solid (issue 17), on FMUs the tests build (tests/tiny_fmus.py), FMI 2 and 3:

* discrete inputs (Integer, Enumeration, Boolean, a discrete Real) of a Model Exchange FMU are set
  only in Event Mode and only when they change (FMI 2.0 3.2.3, FMI 3.0 3.2.1; the test FMUs refuse
  the call in Continuous-Time Mode as the Reference FMUs do), and arrive exactly;
* an FMU that asks to terminate at t = 9 s (Co-Simulation and Model Exchange) ends the run as
  "terminated" at 9 s, with that sample kept;
* MeSlave(rtol=...) reaches CVode over the FMU's DefaultExperiment tolerance;
* a Scheduled-Execution-only FMU is refused with that reason; bad parameter values name the
  parameter and what it expects.
"""
from __future__ import annotations

import numpy as np
import pytest

from blindgrasp.cosim import CosimError, FmuSlave, GaussSeidel, Jacobi, MeSlave, SlaveError, fmu_slave
from tiny_fmus import build

ALGORITHMS = [GaussSeidel, Jacobi]
PAIRS = [("y_c", "real_c_out"), ("y_d", "real_d_out"), ("n", "int_out"), ("mode", "enum_out"), ("flag", "bool_out")]
DISCRETE = ["y_d", "n", "mode", "flag"]
H = 0.05


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("me_discrete")
    return {(m, v): build(d, m, v) for m in ("feedthrough", "pattern", "stopper") for v in (2, 3)}


def _connections():
    ins = ["real_c_in", "real_d_in", "int_in", "enum_in", "bool_in"]
    return [(f"src.{a}", f"ft.{i}") for (a, _), i in zip(PAIRS, ins)]


# ---------------------------------------------------------------- discrete inputs


@pytest.mark.parametrize("v", [2, 3])
def test_the_test_fmu_refuses_discrete_inputs_in_continuous_time_mode(fmus, v):
    """What makes the next test able to fail: the FMU itself refuses fmi2SetInteger /
    fmi3SetInt32 (and a discrete Real) in Continuous-Time Mode, as the standards say."""
    ft = MeSlave(fmus[("feedthrough", v)], "ft")
    ft.setup(0.0)
    try:
        ft.exit_initialization()                     # initial event iteration, then Continuous-Time Mode
        for name in ("int_in", "real_d_in", "bool_in", "enum_in"):
            with pytest.raises(SlaveError, match="cannot be set in Continuous-Time Mode"):
                FmuSlave.set(ft, {name: 1.0})        # the plain setter, not MeSlave's
        FmuSlave.set(ft, {"real_c_in": 0.5})         # a continuous input may be set there
    finally:
        ft.terminate()


@pytest.mark.parametrize("v", [2, 3])
@pytest.mark.parametrize("algorithm", ALGORITHMS, ids=lambda a: a.algorithm)
def test_discrete_inputs_of_a_model_exchange_fmu_arrive_exactly(fmus, algorithm, v):
    """A Co-Simulation source whose Integer (up to 9e8), Enumeration, Boolean and discrete Real
    outputs change over time drives a Model Exchange feedthrough: every output equals its input
    sample by sample (Gauss-Seidel: at the same point; Jacobi: one step late), and each change of
    a discrete value is one input event at that communication point, none otherwise."""
    src, ft = FmuSlave(fmus[("pattern", v)], "src"), MeSlave(fmus[("feedthrough", v)], "ft", rtol=1e-10)
    r = algorithm([src, ft], _connections(), H, order=["src", "ft"]).run(3.0)
    assert r.ok, r.message
    lag = 0 if algorithm is GaussSeidel else 1
    n = len(r.time)
    for a, b in PAIRS:
        np.testing.assert_array_equal(r[b][lag:], r[a][: n - lag], err_msg=f"{a} -> {b}")
    # the source really exercises every type: all three enumeration items, negative and large integers
    assert set(r["mode"]) == {1, 2, 3} and set(r["flag"]) == {0, 1} and r["n"].min() == -9e8 and r["n"].max() == 9e8
    # Gauss-Seidel hands the values of t_k+1 to ft still at t_k, Jacobi those of t_k+1 at t_k+1
    changed = [k for k in range(n - 1) if any(r[a][k + 1] != r[a][k] for a in DISCRETE)]
    inputs = [t for t, kind in ft.events if kind == "input"]
    assert len(changed) > 20
    np.testing.assert_allclose(inputs, r.time[np.array(changed) + lag], rtol=0, atol=1e-12)
    # the continuous input is held over each step: x integrates it as a staircase (CVode at 1e-10
    # on a constant derivative: exact to roundoff)
    held = r["y_c"][1:] if lag == 0 else r["y_c"][:-1]
    np.testing.assert_allclose(r["x"], np.r_[0.0, np.cumsum(H * held)], rtol=0, atol=1e-9)


# ---------------------------------------------------------------- termination


@pytest.mark.parametrize("v", [2, 3])
@pytest.mark.parametrize("kind", ["cs", "me", "me-step"])
@pytest.mark.parametrize("algorithm", ALGORITHMS, ids=lambda a: a.algorithm)
def test_a_slave_that_terminates_at_9_s_ends_the_run_there(fmus, algorithm, kind, v):
    """The stopper asks to terminate at t = 9 s (CS: FMI 3 terminateSimulation, FMI 2 fmi2Discard
    with fmi2Terminated; ME: terminateSimulation of the time event's update, or, "me-step", of
    fmi*CompletedIntegratorStep). The run is "terminated" (not failed) at 9 s; the point 9 s is
    recorded with the other slave stepped to it."""
    stop = fmu_slave(fmus[("stopper", v)], "stop", kind[:2], parameters={"by_step": kind == "me-step"})
    ft = FmuSlave(fmus[("feedthrough", v)], "ft")
    r = algorithm([stop, ft], [("stop.x", "ft.real_c_in")], 0.5, order=["stop", "ft"]).run(20.0)
    assert r.status == "terminated" and not r.ok, r.message
    assert r.message.startswith("at t = 9 s: stop asked to terminate the simulation at t = 9 s"), r.message
    how = {"cs": "fmi2DoStep returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) = fmi2True"
           if v == 2 else "fmi3DoStep: terminateSimulation = true",
           "me": "fmi2NewDiscreteStates" if v == 2 else "fmi3UpdateDiscreteStates",
           "me-step": f"fmi{v}CompletedIntegratorStep"}[kind]
    assert how in r.message, r.message
    assert r.stats["failure"]["slave"] == "stop" and r.stats["failure"]["time"] == 9.0
    np.testing.assert_allclose(r.time, 0.5 * np.arange(19), rtol=0, atol=0)
    assert r["stopped"][-1] == 1 and not r["stopped"][:-1].any()
    x = r["stop.x"]                                                        # ft has an x too
    np.testing.assert_allclose(x, r.time, rtol=0, atol=1e-9)               # x = t, kept at 9 s
    lag = 0 if algorithm is GaussSeidel else 1
    np.testing.assert_allclose(r["real_c_out"][lag:], x[: len(r.time) - lag], rtol=0, atol=1e-12)


@pytest.mark.parametrize("v", [2, 3])
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_a_request_inside_a_step_ends_the_run_at_its_start(fmus, kind, v):
    """h = 0.7 s: 9 s lies inside the step from 8.4 s to 9.1 s; the run ends at 8.4 s (the last
    point every slave reached), "terminated", saying where the slave asked."""
    r = GaussSeidel([fmu_slave(fmus[("stopper", v)], "stop", kind)], [], 0.7).run(20.0)
    assert r.status == "terminated", r.message
    assert "stop asked to terminate the simulation at t = 9 s" in r.message
    assert "inside the communication step from t = 8.4 s to t = 9.1 s; the run ends at its start" in r.message
    assert r.time[-1] == pytest.approx(8.4, abs=1e-12) and r.stats["failure"]["time"] == pytest.approx(9.0)


# ---------------------------------------------------------------- tolerance


def test_rtol_reaches_the_integrator_over_the_default_experiment(tmp_path):
    """The oscillator x'' = -x (x = cos t) with DefaultExperiment tolerance 1e-3: without rtol the
    DefaultExperiment's 1e-3 is used (error > 1e-3 over 10 s); with rtol the error follows it,
    shrinking at least tenfold per hundredfold tighter rtol and below 1e3 rtol (CVode controls the
    local error to rtol; the global error over ~100 restarts and 1.6 periods is a modest multiple)."""
    path = build(tmp_path, "mass", 2, name="loose", kinds=("me",), default_experiment={"tolerance": "1e-3"})

    def error(rtol):
        s = MeSlave(path, "m", rtol=rtol)
        r = GaussSeidel([s], [], 0.1).run(10.0)
        assert r.ok, r.message
        return s.tolerance, np.abs(r["x"] - np.cos(r.time)).max()

    tol, e_default = error(None)
    assert tol == 1e-3 and e_default > 1e-3
    errors = {rtol: error(rtol) for rtol in (1e-6, 1e-8, 1e-10)}
    for rtol, (tol, e) in errors.items():
        assert tol == rtol and e < 1e3 * rtol, (rtol, e)
    e = [errors[k][1] for k in (1e-6, 1e-8, 1e-10)]
    assert e[0] > 10 * e[1] > 100 * e[2], e
    plain = MeSlave(build(tmp_path, "mass", 2, kinds=("me",)), "m")         # no DefaultExperiment tolerance
    assert GaussSeidel([plain], [], 0.1).run(0.2).ok and plain.tolerance == 1e-6
    with pytest.raises(CosimError, match=r"rtol = 0: expected a relative tolerance in \(0, 1\)"):
        MeSlave(path, "m", rtol=0)


# ---------------------------------------------------------------- refusals


def test_scheduled_execution_only_fmu_is_refused(tmp_path):
    path = build(tmp_path, "stopper", 3, name="scheduled", kinds=("se",))
    for make in (FmuSlave, MeSlave, fmu_slave):
        with pytest.raises(CosimError, match="has only the Scheduled Execution interface"):
            make(path)


@pytest.mark.parametrize("v", [2, 3])
def test_bad_parameter_values_name_the_parameter(fmus, v):
    path = fmus[("stopper", v)]
    real, integer = ("Real", "Integer") if v == 2 else ("Float64", "Int32")
    cases = {
        ("t_stop", "abc"): rf"parameter 't_stop' = 'abc': expected a number \({real}\)",
        ("t_stop", None): rf"parameter 't_stop' = None: expected a number \({real}\)",
        ("t_stop", 1e3): r"parameter 't_stop' = 1000.0: expected a value in the variable's range \[0.0, 100.0\]",
        ("code", 2.5): rf"parameter 'code' = 2.5: expected an integer in \[-2147483648, 2147483647\] \({integer}\)",
        ("code", 7): r"parameter 'code' = 7: expected a value in the variable's range \[-5.0, 5.0\]",
        ("verbose", 2): r"parameter 'verbose' = 2: expected a Boolean",
        ("verbose", "yes"): r"parameter 'verbose' = 'yes': expected a Boolean",
        ("level", 4): r"parameter 'level' = 4: expected one of the values of its Enumeration type Mode: "
                      r"1 \(off\), 2 \(slow\), 3 \(fast\)",
    }
    for (name, value), message in cases.items():
        with pytest.raises(CosimError, match=message):
            FmuSlave(path, "s", parameters={name: value})
    # good values of every type are taken, and reach the FMU: it stops at its t_stop
    good = {"t_stop": 3, "code": -5, "verbose": True, "level": 3}
    r = GaussSeidel([MeSlave(path, "s", parameters=good)], [], 0.5).run(20.0)
    assert r.status == "terminated" and r.time[-1] == 3.0
