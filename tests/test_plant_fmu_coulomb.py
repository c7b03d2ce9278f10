"""The plant FMU with Coulomb tips: the contact modes as FMU discrete states, in fmpy's simulate_fmu.

paper_2d_friction with mu_s = mu_k = 0.8 over 40 ms (six switches: tests/test_cosim_coulomb.py).
The FMU's discrete states d (tipK.separated, off_face, slip_dir) enter every generated function;
its event indicators are every zero crossing of the tips; the next d after a crossing and the
modes at the start are generated C from the rules of components/soft_tip.py (switch_expr,
initial_expr). ME: fmi2NewDiscreteStates / fmi3UpdateDiscreteStates switch where fmpy's CVode
located a crossing; CS: the FMU bisects the crossing inside its SDIRK2 inner step.

Physics asserted:
- the generated rule is Hybrid.switch / Hybrid.initial (the monolithic run's), at states along the
  run and at its located switches;
- alone, driven by the monolithic run's torques, the ME and CS FMUs switch the modes as the
  monolithic run does and follow its trajectory (the open-loop plant is unstable: the errors are
  those of tests/test_plant_fmu.py's rolling FMUs, amplified);
- the CS FMU and the plant slave of the co-simulation (IDA with events) agree given the very same
  held torques, to the FMU's SDIRK2 error, second order in its inner step.
"""
import fmpy
import fmpy.validation
import numpy as np
import pytest
from fmpy import read_model_description

from blindgrasp.cosim import FmuSlave, PlantSlave
from blindgrasp.fmu.plant import plant_ode
from blindgrasp.fmu.plant_export import export_plant
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.hybrid import Hybrid
from blindgrasp.solver.initialize import algebraic_state
from test_plant_fmu import COMPARED, TORQUE, U, torque_table     # the rolling plant FMU's test (tests/)

MU, T_END, FINE = 0.8, 0.04, 1e-5
MODES = ["tip1.slip_dir", "tip2.slip_dir", "tip1.separated", "tip2.separated"]


@pytest.fixture(scope="module")
def scenario(scenario_dir):
    return Scenario.load(scenario_dir / "paper_2d_friction.yaml",
                         [f"simulation.stop_time={T_END}", f"simulation.output_interval={FINE}", "solver.jit=false"]
                         + [f"components.{t}.{m}={MU}" for t in ("tip1", "tip2") for m in ("mu_s", "mu_k")])


@pytest.fixture(scope="module")
def recorded(scenario):
    r = prepare(scenario).simulate()
    assert r.ok, r.message
    assert len(r.events) == 6 and {e["component"] for e in r.events} == {"tip1", "tip2"}
    return r


# The warnings the sources must compile cleanly with; the module's FMUs are built with them, so that
# test_sources_with_modes_compile_strictly's exports find the same libraries in the compile cache.
STRICT = ("-O0", "-Wall", "-Wextra", "-Wpedantic", "-Werror")


@pytest.fixture(scope="module")
def fmus(scenario, tmp_path_factory):
    d = tmp_path_factory.mktemp("coulomb_plant_fmus")
    return {(v, k): export_plant(scenario.problem(), d / f"plant{v}{k}.fmu", v, k, cflags=STRICT)
            for v in (2, 3) for k in ("me", "cs")}


def switches(t, res):
    """(time, tip, slip_dir before, after) of every change of a recorded slip_dir."""
    out = []
    for tip in ("tip1", "tip2"):
        sd = np.asarray(res[f"{tip}.slip_dir"])
        out += [(float(t[i + 1]), tip, float(sd[i]), float(sd[i + 1])) for i in np.flatnonzero(np.diff(sd))]
    return sorted(out)


def monolithic_switches(r):
    return [(e["time"], e["component"], e["slip_dir_before"], e["slip_dir_after"]) for e in r.events]


def max_error(res, r):
    t = res["time"]
    on = np.abs(t / FINE - np.round(t / FINE)) < 1e-6
    return max(np.max(np.abs(res[n][on] - np.interp(t[on], r.time, r[n]))) for n in COMPARED)


def test_generated_rule_is_hybrid_switch(scenario, recorded):
    """modes(x, u, p, d), column k = the discrete states (and edge energy) after indicator k's
    crossing; initial(x, u, p, d) = the modes at the start: exactly Hybrid.switch / Hybrid.initial,
    at every 400th sample and on both sides of every located switch of the monolithic run."""
    m = plant_ode(scenario.problem())
    flat, hybrid = m.flat, Hybrid(m.flat)
    cont = [flat.x_names.index(v.name) for v in m.states]
    disc = [flat.x_names.index(v.name) for v in m.discretes]
    inputs = [flat.p_index(f"{n.split('.')[0]}_torque.u[{n.split('[')[1]}") for n in U]
    rest = [k for k in range(len(flat.p_names)) if k not in inputs]

    def at(t, x):
        u = np.array([np.interp(t, recorded.time, recorded[c]) for c in TORQUE])
        p = np.zeros(len(flat.p_names))
        p[inputs], p[rest] = u, m.p0
        return u, p, algebraic_state(flat, x, p)

    states = [(recorded.time[j], np.array([recorded[n][j] for n in flat.x_names]))
              for j in range(0, len(recorded.time), 400)]
    states += [(e["time"], e[side]) for e in recorded.events for side in ("x_before", "x_after")]
    checked = set()
    for t, x in states:
        u, p, z = at(t, x)
        D, X = (np.array(a) for a in m.modes(x[cont], u, m.p0, x[disc]))
        for k in range(len(m.indicators)):
            x_after, _, event = hybrid.switch(k, t, x, z, p)
            assert np.array_equal(D[:, k], x_after[disc]), (t, k, event)
            assert np.allclose(X[:, k], x_after[cont], rtol=1e-12, atol=1e-15), (t, k)
            checked.add((event["before"], event["after"]))
    assert {("slip", "stick"), ("stick", "slip"), ("slip", "separated"), ("stick", "separated")} <= checked
    x0 = np.array([recorded[n][0] for n in flat.x_names])
    u, p, z = at(0.0, x0)
    for d_start in (x0[disc], np.zeros(len(disc))):          # whatever the discrete states held before
        x = x0.copy()
        x[disc] = d_start
        x1, _, start = hybrid.initial(x, algebraic_state(flat, x, p), p)
        d1, xc1 = (np.array(a).ravel() for a in m.initial(x0[cont], u, m.p0, d_start))
        assert np.array_equal(d1, x1[disc]) and np.allclose(xc1, x1[cont], rtol=1e-12, atol=1e-15)
        assert [mode for mode, _ in start.values()] == ["slip", "slip"]


@pytest.mark.parametrize("version", [2, 3])
def test_model_description_declares_the_modes(fmus, version):
    for kind in ("me", "cs"):
        path = fmus[(version, kind)]
        assert fmpy.validation.validate_fmu(str(path)) == []
        md = read_model_description(str(path))
        v = {x.name: x for x in md.modelVariables}
        for n in MODES:
            assert (v[n].causality, v[n].variability, v[n].initial) == ("local", "discrete", "calculated"), n
        names = [f"tip{i}.{e}_indicator" for i in (1, 2) for e in ("contact", "friction", "edge")]
        assert all(v[n].causality == "output" for n in names)
        if kind == "me":
            if version == 2:
                assert md.numberOfEventIndicators == 6
            else:
                assert [e.variable.name for e in md.eventIndicators] == names


@pytest.mark.parametrize("version", [2, 3])
def test_me_fmu_switches_like_the_monolithic_run(fmus, recorded, version):
    """fmpy's CVode (rtol 1e-8) on the ME FMU, the recorded torques interpolated (fmpy's ME input):
    the six switches in the monolithic order, the first three within 1 us (measured 0.25 us), all
    within 50 us (measured 30 us at the last: the open-loop drift moves a slip velocity's zero);
    the states within 5e-4 (measured 2.0e-4 rad at 40 ms)."""
    res = fmpy.simulate_fmu(str(fmus[(version, "me")]), fmi_type="ModelExchange", stop_time=T_END,
                            output_interval=FINE, relative_tolerance=1e-8, input=torque_table(recorded),
                            output=COMPARED + MODES, validate=False)   # (test_model_description_declares_the_modes)
    got, want = switches(res["time"], res), monolithic_switches(recorded)
    assert [g[1:] for g in got] == [w[1:] for w in want]
    dt = np.abs(np.array([g[0] for g in got]) - [w[0] for w in want])
    assert dt[:3].max() < 1e-6 and dt.max() < 5e-5, dt
    assert not res["tip1.separated"].any() and not res["tip2.separated"].any()
    assert max_error(res, recorded) < 5e-4


@pytest.mark.parametrize("version", [2, 3])
def test_cs_fmu_switches_like_the_monolithic_run(fmus, recorded, version):
    """fmpy's CS loop at h = 1e-4 (torques held, sampled at mid-step): the modes at every
    communication point are the monolithic run's, but within a step of its switches; the states
    within 1e-3 (measured 4.7e-4 rad, the held torques, as for the rolling CS FMU)."""
    h = 1e-4
    res = fmpy.simulate_fmu(str(fmus[(version, "cs")]), stop_time=T_END, output_interval=h,
                            input=torque_table(recorded, h / 2), output=COMPARED + MODES, validate=False)
    t = res["time"]
    k = np.rint(t / FINE).astype(int)
    near = np.array([min(abs(e["time"] - s) for e in recorded.events) <= h for s in t])
    for n in MODES:
        assert np.array_equal(res[n][~near], recorded[n][k][~near]), n
    assert [g[1:] for g in switches(t, res)] == [w[1:] for w in monolithic_switches(recorded)]
    assert max_error(res, recorded) < 1e-3


def test_cs_fmu_equals_the_plant_slave_given_the_same_held_torques(fmus, scenario, recorded):
    """The CS FMU (its own event search) against the co-simulation's plant slave (IDA with root
    finding, reltol 1e-10), both stepped at h = 2e-4 with the same held torques: the same mode at
    every communication point and the states within the FMU's SDIRK2 error, which shrinks at
    second order in its inner step (measured 6.8e-6, 1.7e-6 rad for inner steps 1e-4, 5e-5)."""
    h, n = 2e-4, int(round(T_END / 2e-4))

    def drive(slave):
        slave.setup(0.0)
        slave.exit_initialization()
        out = [slave.get(COMPARED + MODES)]
        for j in range(n):
            t = j * h
            slave.set({u: float(np.interp(t + h / 2, recorded.time, recorded[c])) for u, c in zip(U, TORQUE)})
            slave.do_step(t, h)
            out.append(np.array(slave.get(COMPARED + MODES)))
        slave.terminate()
        return np.array(out)

    reference = drive(PlantSlave(scenario.problem()))
    errs = []
    for inner in (1e-4, 5e-5):
        got = drive(FmuSlave(fmus[(3, "cs")], "plant", parameters={"inner_step": inner}))
        assert np.array_equal(got[:, len(COMPARED):], reference[:, len(COMPARED):])
        errs.append(float(np.max(np.abs(got[:, :len(COMPARED)] - reference[:, :len(COMPARED)]))))
    assert errs[1] < 5e-6, errs
    assert 3.0 < errs[0] / errs[1] < 5.0, errs


def test_sources_with_modes_compile_strictly(scenario, tmp_path):
    """-Wall -Wextra -Wpedantic -Werror, as the rolling plant's (the mode switch and the CS event search)."""
    for v, kind in ((2, "cs"), (3, "me")):
        export_plant(scenario.problem(), tmp_path / f"p{v}{kind}.fmu", v, kind, cflags=STRICT)

