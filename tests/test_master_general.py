"""The general master (issue 7, item 1): FMUs the tests build themselves from local C sources
(tests/tiny_fmus.py) run to their analytic results.

* a two-mass oscillator split into two FMUs (Co-Simulation, Model Exchange and mixed): first-order
  convergence to the analytic solution, Gauss-Seidel more accurate than Jacobi;
* Integer and Boolean signals between FMUs, exactly; String and Clock variables refused naming the
  variable only when connected or recorded (an FMU that has one still runs);
* FMI 3 arrays element-wise and whole, FMI 3 integer types;
* a Model Exchange FMU with state and time events (bouncing ball) to its analytic bounces;
* a single FMU (CS and ME) gives what fmpy.simulate_fmu gives;
* an algebraic loop between feedthrough FMUs is refused before the run, naming the loop;
* FMI 3 early return reported with the slave's name, the time and the status.
"""
from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest

from blindgrasp.cosim import CosimError, FmuSlave, GaussSeidel, Jacobi, MeSlave, Slave, fmu_slave
from tiny_fmus import build

W1, W2 = 1.0, math.sqrt(2.0)           # k = m = 1, kc = 0.5: modes sqrt(k/m), sqrt((k + 2 kc)/m)
G, E, H0 = 9.81, 0.7, 1.0              # the ball: gravity, restitution, drop height


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny")
    out = {(m, v): build(d, m, v) for m, v in [("mass", 2), ("coupler", 2), ("counter", 2), ("ball", 2),
                                                 ("ball", 3), ("arraygain", 3)]}
    return out


class Constant(Slave):
    """Outputs given constants."""

    def __init__(self, name, **values):
        super().__init__(name)
        self._outputs, self.values = list(values), values

    def setup(self, t0):
        pass

    def set(self, values):
        self._check_names(list(values), [], "input")

    def get(self, names):
        return np.array([self.values[n] for n in names], dtype=float)

    def do_step(self, t, h):
        pass


def _oscillator(fmus, kinds, algorithm, h, t_end):
    mk = [fmu_slave(fmus[(m, 2)], n, k, **({"rtol": 1e-10} if k == "me" else {}))
          for m, n, k in (("mass", "m1", kinds[0]), ("coupler", "m2", kinds[1]))]
    r = algorithm(mk, [("m1.x", "m2.x1"), ("m2.F", "m1.F")], h, order=["m1", "m2"]).run(t_end)
    assert r.ok, r.message
    t = r.time
    x1, x2 = (np.cos(W1 * t) + np.cos(W2 * t)) / 2, (np.cos(W1 * t) - np.cos(W2 * t)) / 2
    return max(np.abs(r["x"] - x1).max(), np.abs(r["x2"] - x2).max())


@pytest.mark.parametrize("kinds", [("cs", "cs"), ("me", "me"), ("me", "cs")], ids="-".join)
def test_two_mass_oscillator_converges_to_the_analytic_solution(fmus, kinds):
    """x1 = (cos w1 t + cos w2 t)/2, x2 = (cos w1 t - cos w2 t)/2 from x1(0) = 1: the coupling
    force held over the step makes the error first order in h."""
    err = {a: [_oscillator(fmus, kinds, a, h, 2.0) for h in (4e-3, 2e-3)] for a in (GaussSeidel, Jacobi)}
    for a, (e4, e2) in err.items():
        assert e2 < 3e-3 and 1.8 < e4 / e2 < 2.2, (a.algorithm, e4, e2)
    assert err[GaussSeidel][1] < 0.7 * err[Jacobi][1]


def test_model_structure_gives_the_feedthrough(fmus):
    m, c = FmuSlave(fmus[("mass", 2)], "m1"), FmuSlave(fmus[("coupler", 2)], "m2")
    assert m.feedthrough() == {"x": set(), "v": set()}
    assert c.feedthrough() == {"x2": set(), "F": {"x1"}}
    g = FmuSlave(fmus[("arraygain", 3)], "g")
    ft = g.feedthrough()
    assert ft["y[2]"] == {"u[1]", "u[2]", "u[3]"} and ft["m"] == {"n"} and ft["off"] == {"on"}


# ---------------------------------------------------------------- Integer, Boolean, String


@pytest.mark.parametrize("algorithm", [GaussSeidel, Jacobi], ids=lambda a: a.algorithm)
def test_integer_and_boolean_signals_between_fmus(fmus, algorithm):
    """a counts 1 per step; b adds a's count whenever a's count is odd. Integers exactly."""
    src = Constant("src", one=1.0, yes=1.0)
    a, b = FmuSlave(fmus[("counter", 2)], "a"), FmuSlave(fmus[("counter", 2)], "b")
    conn = [("src.one", "a.step"), ("src.yes", "a.enable"), ("a.count", "b.step"), ("a.odd", "b.enable")]
    n = 12
    r = algorithm([src, a, b], conn, 0.1, order=["src", "a", "b"]).run(n * 0.1)
    assert r.ok, r.message
    ca, cb = [0], [0]
    for _ in range(n):       # b steps with a's outputs of the communication point before (GS: a's new ones)
        seen = ca[-1] + 1 if algorithm is GaussSeidel else ca[-1]
        ca.append(ca[-1] + 1)
        cb.append(cb[-1] + ((seen if seen % 2 else 0) if algorithm is GaussSeidel else (ca[-2] if ca[-2] % 2 else 0)))
    assert list(r["a.count"]) == ca and list(r["b.count"]) == cb
    assert list(r["a.odd"]) == [c % 2 for c in ca]
    np.testing.assert_array_equal(r["b.half"], np.array(cb) / 2)
    assert "a.label" not in r and "label" not in r.columns       # the String output is not recorded


def test_string_and_clock_variables_refused_naming_them(fmus):
    src = Constant("src", one=1.0)
    a, b = FmuSlave(fmus[("counter", 2)], "a"), FmuSlave(fmus[("counter", 2)], "b")
    assert a.unsupported == {"label": "String"}
    with pytest.raises(CosimError, match=r"connection a\.label -> b\.step: a\.label is a String variable"):
        GaussSeidel([a, b], [("a.label", "b.step")], 0.1)
    with pytest.raises(CosimError, match=r"record a\.label: a\.label is a String variable"):
        GaussSeidel([src, a], [("src.one", "a.step")], 0.1, record=["a.label"])
    g = FmuSlave(fmus[("arraygain", 3)], "g")
    with pytest.raises(CosimError, match=r"src\.one -> g\.tick: g\.tick is a Clock variable"):
        GaussSeidel([src, g], [("src.one", "g.tick")], 0.1)
    with pytest.raises(CosimError, match=r"parameter 'label' is a String variable"):
        FmuSlave(fmus[("counter", 2)], "c", parameters={"label": 1.0})


def test_values_that_do_not_fit_the_type_are_refused(fmus):
    for value, kind in ((1.5, "Integer"), (2.0 ** 40, "Integer")):
        r = GaussSeidel([Constant("src", v=value), FmuSlave(fmus[("counter", 2)], "a")], [("src.v", "a.step")],
                        0.1).run(0.3)
        assert r.status == "failed" and f"a: step is {kind}; got {value:g}" in r.message, r.message
        assert r.stats["failure"]["variable"] == "step"
    r = GaussSeidel([Constant("src", v=0.5), FmuSlave(fmus[("counter", 2)], "a")], [("src.v", "a.enable")],
                    0.1).run(0.3)
    assert r.status == "failed" and "a: enable is Boolean; got 0.5 (expected 0 or 1)" in r.message


# ---------------------------------------------------------------- FMI 3 arrays and integer types


@pytest.mark.parametrize("algorithm", [GaussSeidel, Jacobi], ids=lambda a: a.algorithm)
def test_fmi3_arrays_elementwise_and_whole(fmus, algorithm):
    """src -> g1.u[k] element by element; g1.y -> g2.u as whole arrays; Int32 -> UInt8 -> Int32;
    Boolean; a Clock that is never connected. y = G u (G = 2, g2: G = 3), m = 2 n mod 256, off = !on."""
    src = Constant("src", a=1.0, b=-2.0, c=0.25, n=100.0, on=1.0)
    g1 = FmuSlave(fmus[("arraygain", 3)], "g1")
    g2 = FmuSlave(fmus[("arraygain", 3)], "g2", parameters={"G": 3.0})
    assert g1.inputs == ["u[1]", "u[2]", "u[3]", "n", "on"] and g1.expand("y") == ["y[1]", "y[2]", "y[3]"]
    conn = [("src.a", "g1.u[1]"), ("src.b", "g1.u[2]"), ("src.c", "g1.u[3]"), ("src.n", "g1.n"),
            ("src.on", "g1.on"), ("g1.y", "g2.u"), ("g1.m", "g2.n"), ("g1.off", "g2.on")]
    r = algorithm([src, g1, g2], conn, 0.1, order=["src", "g1", "g2"], record=["g1.y", "g2.y", "g1.m", "g2.m",
                                                                              "g2.off"]).run(0.5)
    assert r.ok, r.message
    assert r.columns.keys() >= {"g1.y[1]", "g2.y[3]", "g1.m", "g2.m"}
    late = slice(2, None)               # settled after two exchanges (Jacobi: one step per slave)
    np.testing.assert_array_equal(r["g1.y[2]"][late], -4.0)
    np.testing.assert_array_equal(r["g2.y[1]"][late], 6.0)
    np.testing.assert_array_equal(r["g2.y[3]"][late], 1.5)
    np.testing.assert_array_equal(r["g1.m"][late], 200.0)
    np.testing.assert_array_equal(r["g2.m"][late], (2 * 200) % 256)
    np.testing.assert_array_equal(r["off"][late], 1.0)      # g1.off = 0 -> g2.on = 0 -> g2.off = 1
    with pytest.raises(CosimError, match=r"connection g1\.y -> g2\.n: 3 element\(s\) to 1"):
        GaussSeidel([src, g1, g2], [("g1.y", "g2.n")], 0.1)


def test_fmi3_early_return_is_reported(fmus):
    g = FmuSlave(fmus[("arraygain", 3)], "g", parameters={"t_early": 0.055}, early_return_allowed=True)
    r = GaussSeidel([Constant("src", a=1.0), g], [("src.a", "g.u[1]")], 0.01).run(0.1)
    assert r.status == "failed"
    assert "g: fmi3DoStep(t = 0.05 s, h = 0.01 s) returned early at t = 0.055 s (fmi3OK, earlyReturn = true)" \
        in r.message, r.message
    assert r.stats["failure"] == {"slave": "g", "time": 0.055, "fmi_status": "fmi3OK (earlyReturn)"}
    np.testing.assert_allclose(r.time, 0.01 * np.arange(6), atol=1e-15)


# ---------------------------------------------------------------- algebraic loops


def test_algebraic_loop_is_refused_naming_it(fmus):
    g1, g2 = FmuSlave(fmus[("arraygain", 3)], "g1"), FmuSlave(fmus[("arraygain", 3)], "g2")
    with pytest.raises(CosimError) as err:
        Jacobi([g1, g2], [("g1.m", "g2.n"), ("g2.m", "g1.n")], 0.1)
    msg = str(err.value)
    assert "algebraic loop between the feedthrough slaves g1, g2" in msg, msg
    assert ("g1.m -> g2.n => g2.m -> g1.n => g1.m" in msg) or ("g2.m -> g1.n => g1.m -> g2.n => g2.m" in msg), msg
    # the same two slaves without the cycle, and a cycle through a slave without feedthrough, run
    GaussSeidel([g1, g2], [("g1.m", "g2.n"), ("g2.off", "g1.on")], 0.1)
    m, c = FmuSlave(fmus[("mass", 2)], "m1"), FmuSlave(fmus[("coupler", 2)], "m2")
    assert GaussSeidel([m, c], [("m1.x", "m2.x1"), ("m2.F", "m1.F")], 0.1).algebraic_loop() is None


# ---------------------------------------------------------------- Model Exchange with events


def _ball(t):
    """Analytic height of the bouncing ball and its bounce times (h0 = 1, e = 0.7)."""
    t_b, v_b = [math.sqrt(2 * H0 / G)], [math.sqrt(2 * G * H0) * E]
    for _ in range(20):                # Zeno: the bounce times converge (to 2.56 s)
        t_b.append(t_b[-1] + 2 * v_b[-1] / G)
        v_b.append(v_b[-1] * E)
    h = np.where(t < t_b[0], H0 - G * t ** 2 / 2, 0.0)
    for k in range(len(t_b) - 1):
        s = t - t_b[k]
        h = np.where((t >= t_b[k]) & (t < t_b[k + 1]), v_b[k] * s - G * s ** 2 / 2, h)
    return h, t_b


@pytest.mark.parametrize("v", [2, 3])
def test_model_exchange_ball_bounces_at_the_analytic_times(fmus, v):
    ball = MeSlave(fmus[("ball", v)], "ball", rtol=1e-10)
    r = GaussSeidel([ball], [], 0.01).run(2.0)
    assert r.ok, r.message
    h, t_b = _ball(r.time)
    state = [t for t, kind in ball.events if kind == "state"]
    assert len(state) == 4
    np.testing.assert_allclose(state, t_b[:4], rtol=0, atol=1e-7)
    np.testing.assert_allclose(r["h"], h, rtol=0, atol=1e-6)
    # the time event at t_late = 0.7 s: exactly there, and the Boolean output switches with it
    assert [t for t, kind in ball.events if kind == "time"] == [pytest.approx(0.7, abs=1e-12)]
    np.testing.assert_array_equal(r["late"], (r.time >= 0.7 - 1e-12).astype(float))


class Steps(Slave):
    """rate = 1 throughout; inc = 1 before t_switch, 10 from then on (a discrete signal)."""

    def __init__(self, name, t_switch):
        super().__init__(name)
        self._outputs, self.t_switch = ["rate", "inc"], t_switch

    def setup(self, t0):
        self.t = t0

    def set(self, values):
        self._check_names(list(values), [], "input")

    def get(self, names):
        now = {"rate": 1.0, "inc": 1.0 if self.t < self.t_switch - 1e-12 else 10.0}
        return np.array([now[n] for n in names])

    def do_step(self, t, h):
        self.t = t + h


def test_model_exchange_step_events_and_discrete_inputs(tmp_path):
    """fmi2CompletedIntegratorStep asks for Event Mode once x = t has passed the next whole number:
    handled at the end of that integration (the next communication point), where n += inc. The
    Integer input inc changes at t = 1.5 s: set in Event Mode (one "input" event, then and only then;
    Gauss-Seidel hands the source's value of t = 1.5 s to the ticker while it is still at 1.49 s)."""
    ticker = MeSlave(build(tmp_path, "ticker", 2), "ticker")
    r = GaussSeidel([Steps("src", 1.5), ticker], [("src.rate", "ticker.rate"), ("src.inc", "ticker.inc")],
                    0.01).run(3.5)
    assert r.ok, r.message
    steps = [t for t, kind in ticker.events if kind == "step"]
    assert len(steps) == 3
    for k, t in enumerate(steps, start=1):
        assert k <= t < k + 0.01 + 1e-12, (k, t)
    assert [t for t, kind in ticker.events if kind == "input"] == [pytest.approx(1.49, abs=1e-9)]
    want = [sum((1 if s < 1.5 else 10) for s in steps if t >= s - 1e-12) for t in r.time]
    np.testing.assert_array_equal(r["n"], want)
    np.testing.assert_allclose(r["x"], r.time, atol=1e-9)


def test_single_fmus_match_fmpy_simulate_fmu(fmus):
    # Co-Simulation: the same doStep sequence, the same numbers
    r = GaussSeidel([FmuSlave(fmus[("mass", 2)], "m")], [], 0.01).run(1.0)
    ref = fmpy.simulate_fmu(str(fmus[("mass", 2)]), stop_time=1.0, output_interval=0.01, output=["x", "v"])
    np.testing.assert_allclose(r.time, ref["time"], atol=1e-12)
    np.testing.assert_allclose(r["x"], ref["x"], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(r["v"], ref["v"], rtol=1e-14, atol=1e-15)
    assert np.abs(r["x"] - np.cos(r.time)).max() < 1e-9           # and both are the analytic cos t
    # Model Exchange: both CVode at rtol 1e-9; fmpy also samples at events, compare on the grid
    r = GaussSeidel([MeSlave(fmus[("ball", 2)], "b", rtol=1e-9)], [], 0.01).run(2.0)
    ref = fmpy.simulate_fmu(str(fmus[("ball", 2)]), stop_time=2.0, output_interval=0.01, output=["h", "v"],
                            relative_tolerance=1e-9)
    grid = np.array([np.flatnonzero(np.isclose(ref["time"], t, rtol=0, atol=1e-9))[-1] for t in r.time])
    np.testing.assert_allclose(r["h"], ref["h"][grid], rtol=0, atol=1e-6)


def test_interfaces_are_checked(fmus):
    with pytest.raises(CosimError, match=r"has no CoSimulation interface; it is Model Exchange \(use MeSlave\)"):
        FmuSlave(fmus[("ball", 2)], "b")
    with pytest.raises(CosimError, match=r"has no ModelExchange interface"):
        MeSlave(fmus[("arraygain", 3)], "g")
    assert isinstance(fmu_slave(fmus[("ball", 3)]), MeSlave) and type(fmu_slave(fmus[("mass", 2)])) is FmuSlave


def test_each_fmi2_slave_keeps_its_own_log_messages(fmus):
    """Two FMI 2 slaves: a message of one lands in its own `messages` (cosim/fmi2_logger.py), not in
    the slave set up last, and once that one is gone the other still logs (fmpy's process-wide
    proxy sent every message to the last slave set up, and then called its freed callback)."""
    import gc

    from blindgrasp.cosim import SlaveError

    a, b = FmuSlave(fmus[("mass", 2)], "a"), FmuSlave(fmus[("mass", 2)], "b")
    a.setup(0.0)
    b.setup(0.0)
    a.exit_initialization()
    b.exit_initialization()
    with pytest.raises(SlaveError):
        a.do_step(0.0, -1.0)                      # the engine logs "doStep: bad communication point or step"
    assert any("bad communication point" in m for m in a.messages), a.messages
    assert not any("bad communication point" in m for m in b.messages), b.messages
    b.terminate()
    del b
    gc.collect()
    n = len(a.messages)
    with pytest.raises(SlaveError):
        a.do_step(0.0, -1.0)
    assert len(a.messages) > n
    a.terminate()
