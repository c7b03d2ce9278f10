"""The plant FMU's Model Exchange path made solid (issue 17): event indicators clear of zero at the
start, fmpy's simulate_fmu (CVode) at rtol 1e-4 ... 1e-10, and directional derivatives.

Physics asserted:
- the tips start just touching (dx = 0 within roundoff), yet every event indicator starts clear of
  zero by its documented margin (fmu/plant.py indicator_margin: eps r for the contact, eps k r^n /
  eps alpha r for the friction, eps = 1e-9), so an importer's integrator sees no root at t0;
- driven by constant torques (the monolithic run's at t = 0: no input sampling at all, "ZOH-free"),
  the ME FMU in fmpy's CVode follows the IDAS plant (the co-simulation's PlantSlave, reltol 1e-10,
  given the same torques) with a difference that falls with rtol to the reference's floor, with
  the rolling plant's no event and the coulomb plant's mode switches at the reference's instants;
- the directional derivatives (ME: d(x', y)/d(x, u); CS: dy/du) are the central finite
  differences of the FMU's own derivatives and outputs, to the differences' error.
"""
import ctypes

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from blindgrasp.cosim import PlantSlave
from blindgrasp.cosim.fmi2_logger import callbacks
from blindgrasp.fmu.plant import INDICATOR_MARGIN, plant_ode
from blindgrasp.fmu.plant_export import VR, export_plant
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from test_plant_fmu import COMPARED, STRICT, TORQUE, U     # the rolling plant FMU's test (tests/)

T_END, H = 0.05, 1e-4          # the open-loop plant with constant torques loses contact at 0.07 s
RTOLS = (1e-4, 1e-6, 1e-8, 1e-10)
SCENARIOS = {"paper_2d": [], "paper_2d_friction": [f"components.{t}.{m}=0.8" for t in ("tip1", "tip2")
                                                   for m in ("mu_s", "mu_k")]}


@pytest.fixture(scope="module")
def scenarios(scenario_dir):
    return {n: Scenario.load(scenario_dir / f"{n}.yaml", [f"simulation.stop_time={T_END}", "solver.jit=false",
                                                         f"simulation.output_interval={H}"] + extra)
            for n, extra in SCENARIOS.items()}


@pytest.fixture(scope="module")
def fmus(scenarios, tmp_path_factory):
    d = tmp_path_factory.mktemp("plant_me_fmus")
    # STRICT as test_plant_fmu's: the same compiler flags, so their FMUs of one model share its compiled ODE
    out = {(n, v, "me"): export_plant(s.problem(), d / f"{n}{v}me.fmu", v, "me", cflags=STRICT)
           for n, s in scenarios.items() for v in (2, 3)}
    out.update({("paper_2d", v, "cs"): export_plant(scenarios["paper_2d"].problem(), d / f"cs{v}.fmu", v, "cs",
                                                    cflags=STRICT) for v in (2, 3)})
    return out


@pytest.fixture(scope="module")
def torques(scenarios):
    """The monolithic run's joint torques at t = 0 (the controller's squeeze), held constant."""
    r = prepare(scenarios["paper_2d"]).simulate()
    assert r.ok, r.message
    return {n: float(r[c][0]) for n, c in zip(U, TORQUE)}


@pytest.fixture(scope="module")
def references(scenarios, torques):
    """The IDAS plant (reltol 1e-10, events located) given the same constant torques, on the grid H."""
    out = {}
    for name, sc in scenarios.items():
        s = PlantSlave(sc.problem())
        try:
            s.setup(0.0)
            s.set(torques)
            s.exit_initialization()
            rows = [s.get(COMPARED)]
            for k in range(int(round(T_END / H))):
                s.do_step(k * H, H)
                rows.append(s.get(COMPARED))
            out[name] = (np.array(rows), [e["time"] for e in s.mode_switches])
        finally:
            s.terminate()
    return out


class Instance:
    """An fmpy instance of the plant FMU (FMI 2 or 3, ME or CS), initialised, ME in Continuous-Time Mode."""

    def __init__(self, path, version, kind, states=None):
        md = read_model_description(str(path))
        self.md, self.v, self.kind = md, version, kind
        cls = {(2, "me"): FMU2Model, (2, "cs"): FMU2Slave, (3, "me"): FMU3Model, (3, "cs"): FMU3Slave}[version, kind]
        ident = (md.modelExchange if kind == "me" else md.coSimulation).modelIdentifier
        self.fmu = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=ident, instanceName="p")
        if version == 2:          # its own logger: fmpy's default one is shared by the process (cosim/fmi2_logger.py)
            self.messages: list[str] = []
            cb, self._keep = callbacks(lambda env, inst, status, cat, msg: self.messages.append(msg.decode()))
            self.fmu.instantiate(callbacks=cb)
        else:
            self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        if states is not None:        # initial="exact": settable until initialisation ends
            self.set([VR["state"] + i for i in range(len(states))], states)
        self.fmu.exitInitializationMode()
        if kind == "me":
            if version == 2:
                self.fmu.newDiscreteStates()
            else:
                self.fmu.updateDiscreteStates()
            self.fmu.enterContinuousTimeMode()

    def set(self, vrs, values):
        values = [float(x) for x in values]
        return self.fmu.setReal(vrs, values) if self.v == 2 else self.fmu.setFloat64(vrs, values)

    def get(self, vrs):
        return np.array(self.fmu.getReal(vrs) if self.v == 2 else self.fmu.getFloat64(vrs))

    def indicators(self):
        n = len(self.md.eventIndicators) if self.v == 3 else self.md.numberOfEventIndicators
        z = (ctypes.c_double * n)()
        self.fmu.getEventIndicators(z, n)
        return np.array(z)

    def directional(self, unknowns, knowns, seed):
        if self.v == 2:
            return np.array(self.fmu.getDirectionalDerivative(unknowns, knowns, seed))
        return np.array(self.fmu.getDirectionalDerivative(unknowns, knowns, seed, len(unknowns)))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _starts(md):
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


# ------------------------------------------------------------------------- event indicators


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_indicators_start_clear_of_zero(fmus, name, version):
    """dx = 0 at t0 within roundoff (tips just touching); each indicator is > 0 by its margin: the
    contact's eps r (dx + eps r), the friction's eps min(k r^2, alpha r) (stick / slip), the edge's
    own distance (the contact point inside its face)."""
    inst = Instance(fmus[(name, version, "me")], version, "me")
    try:
        md, z = inst.md, inst.indicators()
        ind = [e.variable.name for e in md.eventIndicators] if version == 3 else \
            [n for n in (v.name for v in md.modelVariables) if n.endswith("_indicator")]
        start = _starts(md)
        y = {v.name: v.valueReference for v in md.modelVariables}
        assert len(z) == len(ind) == (2 if name == "paper_2d" else 6)
        for tip in ("tip1", "tip2"):
            r, k, alpha = start[f"{tip}.r"], start[f"{tip}.k"], start[f"{tip}.alpha"]
            dx = inst.get([y[f"{tip}.dx"]])[0]
            assert abs(dx) < 1e-14, dx
            zc = z[ind.index(f"{tip}.contact_indicator")]
            assert zc == pytest.approx(dx + INDICATOR_MARGIN * r, abs=1e-20)
            assert zc > 0.999 * INDICATOR_MARGIN * r > 1e3 * abs(dx)
            if name != "paper_2d":
                zf = z[ind.index(f"{tip}.friction_indicator")]
                assert zf >= 0.999 * INDICATOR_MARGIN * min(k * r ** 2, alpha * r), zf
                assert z[ind.index(f"{tip}.edge_indicator")] > 1e-3      # [m] inside its face
    finally:
        inst.close()


# ------------------------------------------------------ fmpy's CVode at rtol 1e-4 ... 1e-10


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_simulate_fmu_cvode_every_rtol(fmus, references, torques, name, version):
    """Constant torques: no input sampling, so the difference from the IDAS plant is CVode's (atol =
    rtol: the nominals are 1) grown by the open-loop instability (Re lambda up to ~90 1/s: e^(90 T)
    = 90 at T = 0.05 s) down to the reference's floor (IDAS reltol 1e-10, the switches' margin).
    Measured, FMI 2 and 3 alike: rolling 1.1e-4, 5.1e-6, 6.2e-8, 4.4e-10 rad; coulomb 1.4e-3,
    8.7e-7, 1.7e-8, 5.6e-9 rad at rtol 1e-4, 1e-6, 1e-8, 1e-10. Bound: 100 rtol + 1e-8."""
    ref, switches = references[name]
    errors = []
    for rtol in RTOLS:
        res = fmpy.simulate_fmu(str(fmus[(name, version, "me")]), fmi_type="ModelExchange", solver="CVode",
                                stop_time=T_END, output_interval=H, relative_tolerance=rtol, start_values=torques,
                                output=COMPARED, record_events=True, validate=rtol == RTOLS[0])   # once per FMU
        t = res["time"]
        assert t[-1] == pytest.approx(T_END)
        events = t[1:][np.diff(t) == 0]            # an event is recorded twice (before / after)
        on = np.abs(t / H - np.round(t / H)) < 1e-9
        k = np.round(t[on] / H).astype(int)
        errors.append(max(np.max(np.abs(res[n][on] - ref[k, j])) for j, n in enumerate(COMPARED)))
        assert errors[-1] < 100 * rtol + 1e-8, (rtol, errors)
        # the rolling plant keeps contact (no event: none at t0 either); the coulomb plant switches
        # where IDAS does (the margin moves a switch by ~1e-10 s; CVode's root at rtol 1e-4: ~1e-6 s)
        assert len(events) == len(switches), (rtol, events, switches)
        assert np.all(np.abs(np.array(events) - switches) < (1e-5 if rtol > 1e-6 else 1e-7)), (events, switches)
    assert all(a > b for a, b in zip(errors, errors[1:])), errors          # falls with rtol
    assert len(references["paper_2d_friction"][1]) == 2 and not references["paper_2d"][1]


# ------------------------------------------------------------------- directional derivatives


@pytest.fixture(scope="module")
def along_run(scenarios, torques):
    """A state along the run with the constant torques (t = 0.02 s), from the IDAS plant, and the
    torques: derivatives away from the start's zeros (f = lambda = 0 there)."""
    problem = scenarios["paper_2d"].problem()
    s = PlantSlave(problem)
    try:
        s.setup(0.0)
        s.set(torques)
        s.exit_initialization()
        s.do_step(0.0, 0.02)
        return np.array(s.get([v.name for v in plant_ode(problem).states])), np.array([torques[n] for n in U])
    finally:
        s.terminate()


def _central(f, v, h):
    """Columns (f(v + h_j e_j) - f(v - h_j e_j)) / (2 h_j)."""
    cols = []
    for j in range(len(v)):
        e = np.zeros(len(v))
        e[j] = h[j]
        cols.append((f(v + e) - f(v - e)) / (2 * h[j]))
    return np.array(cols).T


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["me", "cs"])
def test_directional_derivatives_are_central_differences(fmus, along_run, version, kind):
    """ME: d(x', y)/d(x, u), the state Jacobian for implicit integrators; CS: dy/du at the current
    state. Against central differences D(h) of the FMU's own x' and y with steps h = 1e-6 (1 + |v|):
    their truncation error is O(h^2), so |D(h) - D(2h)| / 3 estimates it; with the roundoff of the
    differences (1e3 eps |f| / h: the symbolic solve's x' carries ~1e-10 relative error, cond ~4e5)
    each row's worst difference must be within twice the estimate plus that roundoff. Measured: ME
    0.50 of the bound (the error is the truncation: 9.5e-4, 9.5e-6, 9.5e-8 of the row's largest
    entry at h = 1e-4, 1e-5, 1e-6), CS 5e-4 (dy/du: 3e-12 relative, the roundoff's)."""
    x, u = along_run
    inst = Instance(fmus[("paper_2d", version, kind)], version, kind, states=x)
    try:
        nx, nu, md = len(x), len(u), inst.md
        ny = sum(1 for v in md.modelVariables if VR["output"] < v.valueReference < VR["parameter"])
        vx, vu = [VR["state"] + i for i in range(nx)], [VR["input"] + i for i in range(nu)]
        vdx, vy = [VR["derivative"] + i for i in range(nx)], [VR["output"] + i for i in range(ny)]
        inst.set(vu, u)
        me = kind == "me"
        unknowns = (vdx if me else []) + vy
        knowns = (vx if me else []) + vu
        v0 = np.concatenate([x, u]) if me else u.copy()

        def values(v):
            if me:
                xs = (ctypes.c_double * nx)(*v[:nx])
                inst.fmu.setContinuousStates(xs, nx)
            inst.set(vu, v[-nu:])
            return inst.get(unknowns)

        f0 = values(v0)
        J = np.array([inst.directional(unknowns, [k], [1.0]) for k in knowns]).T
        # one call with a combined seed is the matrix times the seed (FMI: a directional derivative)
        seed = np.linspace(-1.0, 1.0, len(knowns))
        np.testing.assert_allclose(inst.directional(unknowns, knowns, seed), J @ seed, rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(J)))
        h = 1e-6 * (1.0 + np.abs(v0))
        D1, D2 = _central(values, v0, h), _central(values, v0, 2 * h)
        values(v0)
        trunc = np.abs(D1 - D2) / 3          # D(2h)'s truncation error is 4 x D(h)'s (O(h^2))
        noise = 1e3 * np.finfo(float).eps * (np.abs(f0)[:, None] + 1.0) / h[None, :]
        ratio = np.max(np.abs(J - D1), axis=1) / (2 * np.max(trunc, axis=1) + np.max(noise, axis=1))
        assert np.all(ratio <= 1.0), ratio
        names = [v.name for v in sorted((v for v in md.modelVariables if v.valueReference in vy),
                                        key=lambda v: v.valueReference)]
        lam = (nx if me else 0) + names.index("tip1.lambda")
        assert np.max(np.abs(J[lam, -nu:])) > 1.0          # [N / N.m] the rolling force feeds through
        if me:       # kinematic rows: d(q')/d(qd) = 1, nothing else; the accelerations respond to the angles
            states = [v.name for v in sorted((v for v in md.modelVariables if v.valueReference in vx),
                                             key=lambda v: v.valueReference)]
            for i, n in enumerate(states):
                if ".q[" in n:
                    row = np.zeros(nx + nu)
                    row[states.index(n.replace(".q[", ".qd["))] = 1.0
                    assert np.array_equal(J[i], row), n
            assert np.linalg.matrix_rank(J[:nx, :nx]) > nx // 2
        else:        # a state (here the joint angles, outputs) does not depend on the input at the same instant
            q = [VR["state"] + i for i in range(nx)]
            assert np.all(inst.directional(q, vu, np.ones(nu)) == 0.0)
            with pytest.raises(Exception):                 # CS: the states are not knowns
                inst.directional(vy, [VR["state"]], [1.0])
        with pytest.raises(Exception):                     # a parameter is not a known
            inst.directional(vy, [VR["parameter"]], [1.0])
    finally:
        inst.close()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_our_me_slave_sees_no_event_at_the_start(fmus, scenarios, name, version):
    """The plant ME FMU closed with the exported controller in our master (MeSlave, CVode at rtol
    1e-8): besides the initial event, no event in the first millisecond (the indicators started at
    -1.7e-18 and -1.65e-15 and gave two in the first nanosecond); the coulomb tips' first real
    switch comes later (3.5 ms at mu = 0.8)."""
    from blindgrasp.cosim import FmuSlave, GaussSeidel, MeSlave, controller_connections
    from blindgrasp.cosim_report import controller_fmu
    from blindgrasp.fmu.controller import controller_of

    problem = scenarios[name].problem()
    system = problem.build()
    cname = controller_of(system).name
    plant = MeSlave(fmus[(name, version, "me")], "plant", rtol=1e-8)
    ctrl = FmuSlave(controller_fmu(problem, version), cname)
    r = GaussSeidel([plant, ctrl], controller_connections(system, "plant", cname), 2.5e-4).run(2e-3)
    assert r.ok, r.message
    assert plant.events[0] == (0.0, "initial")
    assert not [e for e in plant.events[1:] if e[0] < 1e-3], plant.events
