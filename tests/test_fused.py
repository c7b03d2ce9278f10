"""GaussSeidel's fused loop (cosim/fused.py): the Jacobian-coupled communication steps in C give
the Python path's results bit for bit (the same operations in the same order on the same
buffers), and its failures end the run as the Python path's do (status, message, time, samples).

paper_2d, Gauss-Seidel, Jacobian coupling, 4 ms, the plant's LIMEX step in C (the Jacobian kept
for two steps), the exported controller FMU (FMI 2 and 3).
"""
import numpy as np
import pytest

from blindgrasp.cosim import FmuSlave, GaussSeidel, PlantSlave, SlaveError, controller_connections
from blindgrasp.cosim import fused as fused_module
from blindgrasp.cosim.coupling import JacobianCoupling
from blindgrasp.fmu import export_function
from blindgrasp.fmu.controller import controller_of, controller_spec

H = 4e-3
HORIZON = 0.3


@pytest.fixture(scope="module")
def plant(paper_2d_4ms):
    return PlantSlave(paper_2d_4ms, method="limex")


def run(problem, plant, fmu, fused, t_end=HORIZON, parameters=None, on_contact_loss="stop", **kw):
    """(result, the slaves' state after the run) of one Gauss-Seidel run."""
    plant.on_contact_loss = on_contact_loss
    connections = controller_connections(problem.build())
    ctrl = FmuSlave(fmu, "controller", parameters=parameters)
    coupling = JacobianCoupling(plant, ctrl, connections)
    try:
        r = GaussSeidel([plant, ctrl], connections, H, fused=fused, **kw).run(t_end)
    finally:
        coupling.detach()
    state = {"x": plant.x.copy(), "z": plant.z.copy(), "p": plant.p.copy(), "t": plant.t, "D": plant.D.copy(),
             "r": plant.r.copy(), "jac_age": plant._jac_age, "jac_of": plant._c_limex._jac_of,
             "note": plant.contact_note, "ctrl_t": ctrl.t, "messages": list(ctrl.messages),
             "coupling_first": coupling._last is None, "P": plant._full_p(),
             "curvature memory": coupling._in_c.assemble.arrays[4].copy() if coupling._in_c else None}
    try:                                    # the outputs from the state left (z, D, x_ref, r, p)
        state["f"] = plant.get(["tip1.f", "tip2.f"]).copy()
    except SlaveError as err:
        state["f"] = str(err)
    return r, state


def assert_same(a, b):
    (ra, sa), (rb, sb) = a, b
    assert (ra.status, ra.message, ra.stats.get("failure")) == (rb.status, rb.message, rb.stats.get("failure"))
    assert list(ra.columns) == list(rb.columns) and len(ra.time) == len(rb.time)
    for c in ["time", *ra.columns]:
        assert np.array_equal(ra[c], rb[c]), c              # bit for bit
    assert ra.stats["slave_steps"] == rb.stats["slave_steps"]
    for k in sa:
        va, vb = sa[k], sb[k]
        assert (np.array_equal(va, vb) if isinstance(va, np.ndarray) else va == vb), k


@pytest.mark.parametrize("v", [2, 3])
def test_the_fused_loop_is_the_python_path(paper_2d_4ms, plant, controller_fmus, v):
    python = run(paper_2d_4ms, plant, controller_fmus[v], fused=False)
    fused = run(paper_2d_4ms, plant, controller_fmus[v], fused=True)
    assert python[0].ok and python[0].stats["fused_steps"] == 0
    steps = round(HORIZON / H)
    assert fused[0].stats["fused_steps"] == steps                  # every step in C
    assert np.ptp(fused[0]["object.theta"]) > 1e-4                 # the grasp moved
    assert_same(python, fused)
    assert fused[0].stats["slave_time"]["plant"] > 0 and fused[0].stats["slave_time"]["controller"] > 0


def test_switched_off_by_the_environment(paper_2d_4ms, plant, controller_fmus, monkeypatch):
    monkeypatch.setenv("BLINDGRASP_FUSED", "0")
    r, _ = run(paper_2d_4ms, plant, controller_fmus[2], fused=True, t_end=0.02)
    assert r.ok and r.stats["fused_steps"] == 0


def test_progress_is_reported_between_chunks(paper_2d_4ms, plant, controller_fmus, monkeypatch):
    monkeypatch.setattr(fused_module, "CHUNK", 16)
    seen = []
    r, _ = run(paper_2d_4ms, plant, controller_fmus[2], fused=True, progress=seen.append, progress_interval=0.0)
    n = round(HORIZON / H)
    assert r.ok and r.stats["fused_steps"] == n
    assert [p.steps for p in seen] == list(range(16, n, 16)) + [n]
    assert seen[-1].t == pytest.approx(HORIZON)


@pytest.mark.parametrize("v", [2, 3])
def test_a_discarded_step_ends_the_run_as_in_python(paper_2d_4ms, plant, tmp_path, v):
    """The controller FMU rejects every step ending after 0.102 s (fmiXDiscard, and logs why): the
    fused loop stops at that step and the master reports it as the Python path does."""
    ctrl = controller_of(paper_2d_4ms.build())
    spec = controller_spec(ctrl, (0.0, paper_2d_4ms.stop_time, paper_2d_4ms.output_interval))
    fmu = export_function(ctrl.law, spec, tmp_path / "discard.fmu", v, cflags=("-DBG_TEST_DISCARD_FROM=0.102",))
    python = run(paper_2d_4ms, plant, fmu, fused=False)
    fused = run(paper_2d_4ms, plant, fmu, fused=True)
    r = fused[0]
    assert r.status == "failed" and f"returned fmi{v}Discard" in r.message
    assert "rejected" in r.message                                  # the FMU's own message, quoted
    assert r.stats["failure"]["time"] == pytest.approx(0.1)        # the step from 0.1 s to 0.104 s
    assert r.stats["fused_steps"] == round(0.1 / H)
    assert_same(python, fused)


@pytest.mark.parametrize("f_d, mode, status, control", [(-1.0, "stop", "contact_lost", True),
                                                        (-0.2, "continue", "ok", True),
                                                        (-1.0, "continue", "ok", True),
                                                        (-1.0, "continue", "failed", False)])
def test_contact_loss_as_in_python(paper_2d_4ms, plant, controller_fmus, f_d, mode, status, control):
    """f_d < 0 pulls the fingers off the object: a tip's monitor (contact force f) falls to 0 at the
    first step. "stop" ends the run there (ContactLost); "continue" notes it once and runs on in C;
    with f_d = -1 the object then flies off: the LIMEX step's order control follows it (halving the
    basic steps where the 6th column misses the tolerance), while at fixed order (control off) the
    step blows up and fails (its state not finite)."""
    c = plant._compiled_limex()
    kept = c.tolerance
    c.control(kept if control else None)
    try:
        python, fused = (run(paper_2d_4ms, plant, controller_fmus[2], fused=f, parameters={"f_d": f_d},
                             on_contact_loss=mode) for f in (False, True))
    finally:
        c.control(kept)
    r, state = fused
    assert r.status == status, r.message
    if mode == "stop":
        assert "contact lost at t = 0.004 s" in r.message and r.stats["fused_steps"] == 0
    else:
        assert state["note"].startswith("contact lost at t = 0.004 s") and "run continued as asked" in state["note"]
        assert r.stats["fused_steps"] == len(r.time) - 2                # the first step in Python: the note
    if status == "failed":
        assert "the plant step (C) failed: the state is not finite" in r.message
    assert_same(python, fused)


@pytest.fixture(scope="module")
def observing(paper_2d_4ms):
    return PlantSlave(paper_2d_4ms, method="limex", observe=["tip1.f", "tip2.lambda"])


def test_observed_outputs_as_in_python(paper_2d_4ms, observing, controller_fmus):
    """Recorded plant outputs of z (a tip's force and rolling multiplier) are computed after each
    chunk from the stored steps, by the plant's own compiled functions: the same numbers."""
    python = run(paper_2d_4ms, observing, controller_fmus[2], fused=False)
    fused = run(paper_2d_4ms, observing, controller_fmus[2], fused=True)
    assert fused[0].stats["fused_steps"] == round(HORIZON / H) and np.all(fused[0]["tip1.f"][1:] > 0)
    assert_same(python, fused)


def test_an_observed_output_that_fails_as_in_python(paper_2d_4ms, observing, controller_fmus):
    """The plant's consistent z with the new inputs not finite at the 40th sample (its solve made to
    give NaN at exactly that state): the run ends at that step with the Python path's message,
    samples and plant state (the C loop, ahead by then, is cut back)."""
    import casadi as ca

    from blindgrasp.cosim.fastcall import FastCall

    real = observing._z_of
    r0, _ = run(paper_2d_4ms, observing, controller_fmus[2], fused=False)
    x40 = np.array([r0[n][40] for n in observing.flat.x_names])
    f = real.fn
    x, zg, P = (ca.MX.sym(n, f.nnz_in(k)) for k, n in enumerate(("x", "zg", "P")))
    z, xd = f(x, zg, P)
    at40 = ca.if_else(ca.norm_inf(x - ca.DM(x40)) == 0, np.nan, 0)
    results = []
    for fused in (False, True):
        observing._z_of = FastCall(ca.Function("z_of_fails_at_40", [x, zg, P], [z + at40, xd]))
        try:
            results.append(run(paper_2d_4ms, observing, controller_fmus[2], fused=fused))
        finally:
            observing._z_of = real
    r = results[1][0]
    assert r.status == "failed" and "no consistent accelerations and multipliers" in r.message, r.message
    assert len(r.time) == 40 and r.stats["fused_steps"] == 39
    assert_same(*results)
