"""The on-disk compile cache of the DAE (solver/cache.py) and the vectorised CSV writer.

Cache mechanics (hits, damaged entries, the background compile, locks) use a small damped
oscillator written as a semi-explicit DAE, which compiles in a fraction of a second; the paper's DAE
is used where its structure matters (what the key covers, the same trajectory compiled or not).
"""
from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from blindgrasp.results import CSV_BLOCK, read_csv, write_csv
from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver import Result, cache

GRID = [0.1 * k for k in range(1, 51)]
OPTS = {"abstol": 1e-12, "reltol": 1e-10, "calc_ic": True}


def oscillator(cubic: bool = False) -> dict:
    """q'' + c q' + k q (or k q^3) = 0, the acceleration as the algebraic variable."""
    x, a, p = ca.SX.sym("x", 2), ca.SX.sym("a"), ca.SX.sym("p", 2)
    spring = p[0] * (x[0] ** 3 if cubic else x[0])
    return {"x": x, "z": a, "p": p, "ode": ca.vertcat(x[1], a), "alg": a + spring + p[1] * x[1],
            "quad": x[1] ** 2}


def run(F, p=(4.0, 0.3)):
    sol = F(x0=[1.0, 0.0], z0=-4.0, p=list(p))
    return np.array(sol["xf"]), np.array(sol["qf"])


def entry_files(directory, suffix):
    return sorted(directory.glob(f"*{suffix}"))


def dae_entries(directory):
    """The manifests of DAE entries (their functions named); a library loaded by ctypes (the result
    table's number formatter, solver/csv_rows.py, that a run writing results.csv compiles) names none."""
    return [p for p in entry_files(directory, ".json") if json.loads(p.read_text())["functions"]]


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("BLINDGRASP_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_second_build_loads_without_compiling(cache_dir):
    dae = oscillator()
    before = dict(cache.stats)
    F1 = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True, wait=True)
    assert cache.stats["compiles"] == before["compiles"] + 1
    [lib] = entry_files(cache_dir, ".so")
    stamp = (lib.stat().st_ino, lib.stat().st_mtime_ns)
    # another build, other grid and other parameter values: the same code, so no compiler, and
    # found through the alias: not even code generation
    generated = cache.stats["generated"]
    F2 = cache.build_integrator("osc", dae, 0.0, GRID[:20], OPTS, True, wait=True)
    assert cache.stats["compiles"] == before["compiles"] + 1 and cache.stats["generated"] == generated
    assert cache.stats["hits"] == before["hits"] + 1
    assert cache.is_compiled(F1) and cache.is_compiled(F2)
    assert entry_files(cache_dir, ".so") == [lib] and (lib.stat().st_ino, lib.stat().st_mtime_ns) == stamp
    F0 = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, False)
    assert not cache.is_compiled(F0)
    x_vm, q_vm = run(F0, (9.0, 0.1))
    x_c, q_c = run(F1, (9.0, 0.1))
    assert np.max(np.abs(x_vm - x_c)) <= 1e-12 and np.max(np.abs(q_vm - q_c)) <= 1e-12
    short = cache.build_integrator("osc", dae, 0.0, GRID[:20], OPTS, False)
    assert np.max(np.abs(run(F2, (9.0, 0.1))[0] - run(short, (9.0, 0.1))[0])) <= 1e-12


def key_of(prepared) -> tuple[str, str]:
    """(entry key over the generated code, alias key over the DAE's expressions and options)."""
    sim = prepared.simulator
    opts = sim._opts(calc_ic=True)
    F = ca.integrator("plant", "idas", sim.dae, 0.0, [0.1, 0.2], opts)
    return cache.entry_key(cache.generated_code(F)[1], cache.compiler()), cache.alias_key(
        "plant", cache.dae_function(sim.dae).serialize(), opts)


def test_key_covers_structure_not_parameter_values(scenario_dir, paper_2d):
    base = key_of(paper_2d[0])
    # other parameter values, another horizon, the parallel object (theta0 = 0): one library
    stiffer = prepare(Scenario.load(scenario_dir / "paper_2d.yaml",
                                    ["components.tip1.k=1e5", "simulation.stop_time=2"]))
    parallel = prepare(Scenario.load(scenario_dir / "paper_2d_parallel.yaml"))
    assert key_of(stiffer) == base and key_of(parallel) == base
    # a third link on finger 2 is another DAE: another key
    three = prepare(Scenario.load(scenario_dir / "paper_2d.yaml", [
        "components.finger2.lengths=[0.065, 0.04, 0.03]", "components.finger2.masses=[0.045, 0.02, 0.01]",
        "components.finger2.inertias=[1.584e-5, 3e-6, 1e-6]"]))
    two_two = prepare(Scenario.load(scenario_dir / "two_two_links.yaml"))
    hertz = prepare(Scenario.load(scenario_dir / "paper_2d.yaml", ["components.tip1.law=hertz"]))
    keys = [base, key_of(three), key_of(two_two), key_of(hertz)]     # other links, another tip force law
    assert len({k[0] for k in keys}) == 4 and len({k[1] for k in keys}) == 4
    # options that only set numbers for IDAS do not change the code (so the alias leaves them out)
    sim = paper_2d[0].simulator
    numeric = {**sim._opts(calc_ic=True), "abstol": 1e-6, "reltol": 1e-4, "max_num_steps": 10,
               "abstolv": [1e-9] * (sim.flat.x.numel() + sim.flat.z.numel()), "init_xdot": [0.0] * sim.flat.x.numel()}
    assert set(numeric) - set(sim._opts(calc_ic=True)) | {"abstol", "reltol", "max_num_steps"} == cache.NUMERIC_OPTIONS
    F = ca.integrator("plant", "idas", sim.dae, 0.0, [0.1, 0.2], numeric)
    assert cache.entry_key(cache.generated_code(F)[1], cache.compiler()) == base[0]
    assert cache.alias_key("plant", cache.dae_function(sim.dae).serialize(), numeric) == base[1]
    # the key covers the generated code, the compiler and its flags
    names, src = cache.generated_code(ca.integrator("o", "idas", oscillator(), 0.0, GRID, OPTS))
    _, src3 = cache.generated_code(ca.integrator("o", "idas", oscillator(cubic=True), 0.0, GRID, OPTS))
    cc = cache.compiler()
    assert "daeF" in names and "jacF" in names
    assert len({cache.entry_key(src, cc), cache.entry_key(src3, cc), cache.entry_key(src, (cc[0], "gcc 0.1")),
                cache.entry_key(src, ("/usr/bin/other-cc", cc[1])),
                cache.entry_key(src, cc, ("-O0", "-fPIC", "-shared"))}) == 5


@pytest.mark.parametrize("damage", ["truncated", "garbage", "manifest", "alias"])
def test_damaged_entry_is_recompiled(cache_dir, damage):
    dae = oscillator()
    reference = run(cache.build_integrator("osc", dae, 0.0, GRID, OPTS, False))[0]
    cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True, wait=True)
    [lib] = entry_files(cache_dir, ".so")
    [manifest] = entry_files(cache_dir, ".json")
    if damage == "truncated":
        lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 2])
    elif damage == "garbage":
        lib.write_bytes(b"\x7fELF" + b"\0" * 4000)
    elif damage == "manifest":
        manifest.write_text(manifest.read_text()[:20])
    else:
        [alias] = entry_files(cache_dir, ".alias")
        alias.write_text("../../etc/passwd")
    before = cache.stats["compiles"]
    F = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True, wait=True)
    # a damaged library or manifest is compiled again; a damaged alias only costs a code generation
    assert cache.stats["compiles"] == before + (damage != "alias") and cache.is_compiled(F)
    assert np.max(np.abs(run(F)[0] - reference)) <= 1e-12
    meta = json.loads(manifest.read_text())
    assert cache.sha256_file(cache_dir / meta["library"]) == meta["sha256"]


def test_background_compile_publishes_and_upgrades(cache_dir):
    dae = oscillator(cubic=True)
    before = cache.stats["background"]
    F = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True)
    assert not cache.is_compiled(F)                   # this call did not wait for the compiler
    assert cache.stats["background"] == before + 1
    # a second process (here: call) does not start the same compile again while one runs
    G = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True)
    assert cache.stats["background"] == before + 1
    deadline = time.monotonic() + 120
    while not entry_files(cache_dir, ".json") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert entry_files(cache_dir, ".json"), "the background compile published no entry"
    while entry_files(cache_dir, ".lock") and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not list(cache_dir.glob(".*")), "temporary files left behind"
    F2 = cache.upgrade(F)
    assert cache.is_compiled(F2) and cache.upgrade(F2) is F2
    assert np.max(np.abs(run(F2)[0] - run(F)[0])) <= 1e-12
    assert cache.is_compiled(cache.upgrade(G))      # G: a hit, or waiting for the same compile


def test_concurrent_builds_publish_one_sound_entry(cache_dir):
    """Four processes miss at once: one compiles, the others wait for it (solver/_compile.py
    exclusive) and load its entry; each gets working code; one entry remains."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import test_cache as t; from blindgrasp.solver import cache;"
            "F = cache.build_integrator('osc', t.oscillator(), 0.0, t.GRID, t.OPTS, True, wait=True);"
            "print(cache.is_compiled(F), repr(float(t.run(F)[0][0, -1])), cache.stats['compiles'])")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(Path(__file__).parent)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    lines = [out.split() for out, _ in outs]
    reference = run(cache.build_integrator("osc", oscillator(), 0.0, GRID, OPTS, False))[0][0, -1]
    assert {" ".join(line[:2]) for line in lines} == {f"True {float(reference)!r}"}
    assert sum(int(line[2]) for line in lines) == 1, lines
    [manifest] = entry_files(cache_dir, ".json")
    meta = json.loads(manifest.read_text())
    assert [p.name for p in entry_files(cache_dir, ".so")] == [meta["library"]]
    assert cache.sha256_file(cache_dir / meta["library"]) == meta["sha256"]
    assert not list(cache_dir.glob(".*")), "temporary files left behind"


def test_no_compiler_runs_on_the_virtual_machine(cache_dir, monkeypatch):
    monkeypatch.setenv("CC", str(cache_dir / "no-such-cc"))
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        F = cache.build_integrator("osc", oscillator(), 0.0, GRID, OPTS, True)
    assert not cache.is_compiled(F)
    x, _ = run(F)
    # the damped oscillator: q(t) = e^{-ct/2} (cos wt + c/(2w) sin wt), w = sqrt(k - c^2/4)
    t = np.array(GRID)
    w = np.sqrt(4.0 - 0.3 ** 2 / 4)
    assert np.allclose(x[0], np.exp(-0.15 * t) * (np.cos(w * t) + 0.15 / w * np.sin(w * t)), atol=1e-8)
    assert not list(cache_dir.iterdir())


def test_failed_compile_is_reported_and_not_retried(cache_dir, monkeypatch):
    """A compiler that fails (here `true`: success, but no library) leaves its reason for the
    next run, which warns and runs on the virtual machine without trying again."""
    monkeypatch.setenv("CC", shutil.which("true"))
    dae = oscillator()
    F = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True)      # background
    deadline = time.monotonic() + 120
    while not entry_files(cache_dir, ".failed") and time.monotonic() < deadline:
        time.sleep(0.1)
    [failed] = entry_files(cache_dir, ".failed")
    assert "wrote no library" in failed.read_text()
    background = cache.stats["background"]
    with pytest.warns(RuntimeWarning, match="failed before"):
        G = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True)
    assert cache.stats["background"] == background and not cache.is_compiled(G)
    assert not cache.is_compiled(cache.upgrade(F))
    with pytest.warns(RuntimeWarning, match="wrote no library"):      # the same, compiled in-process
        H = cache.build_integrator("osc", oscillator(cubic=True), 0.0, GRID, OPTS, True, wait=True)
    assert not cache.is_compiled(H) and np.isfinite(run(H)[0]).all()


def test_unwritable_cache_runs_on_the_virtual_machine(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("BLINDGRASP_CACHE_DIR", str(blocker / "cache"))
    for wait in (False, True):
        with pytest.warns(RuntimeWarning, match="a-file/cache"):      # names the directory
            F = cache.build_integrator("osc", oscillator(), 0.0, GRID, OPTS, True, wait=wait)
        assert not cache.is_compiled(F) and np.isfinite(run(F)[0]).all()


def test_stale_lock_is_taken_over(cache_dir):
    """A lock left by a compile that died (older than LOCK_STALE) does not block the cache forever."""
    dae = oscillator()
    lock = cache_dir / f"{cache.alias_key('osc', cache.dae_function(dae).serialize(), OPTS)}.lock"
    lock.touch()
    old = time.time() - cache.LOCK_STALE - 10
    os.utime(lock, (old, old))
    before = cache.stats["background"]
    F = cache.build_integrator("osc", dae, 0.0, GRID, OPTS, True)
    assert cache.stats["background"] == before + 1
    deadline = time.monotonic() + 120
    while lock.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert cache.is_compiled(cache.upgrade(F))


def _helpers():
    """Two small functions of the kind a slave evaluates every step (an SX solve, an MX call of it)."""
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    A = ca.vertcat(ca.horzcat(2 + p[0], x[0], 0), ca.horzcat(x[1], 3, p[1]), ca.horzcat(0, 1, 4 + x[2] ** 2))
    z = ca.solve(A, ca.sin(x) * p[0])
    f = ca.Function("helper_z", [x, p], [z, ca.dot(z, z)])
    xm, pm = ca.MX.sym("x", 3), ca.MX.sym("p", 2)
    g = ca.Function("helper_g", [xm, pm], [f(xm, pm)[0] * 2 + xm])
    return [f, g]


def test_compiled_helpers_equal_the_vm_and_load_from_the_cache(cache_dir):
    """cache.compiled: the functions' C code, compiled once into the cache and loaded after that
    (another slave, another process: no compile), the same numbers to the last bit."""
    functions = _helpers()
    before = cache.stats["compiles"]
    fc, gc = cache.compiled(functions, "test helpers")
    assert cache.stats["compiles"] == before + 1 and fc.class_name() == gc.class_name() == "External"
    again = cache.compiled(_helpers(), "test helpers")
    assert cache.stats["compiles"] == before + 1 and again[0].class_name() == "External"
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, p = rng.normal(size=3), rng.normal(size=2)
        for vm, c in zip(functions, (fc, gc)):
            for a, b in zip(vm(x, p) if vm.n_out() > 1 else [vm(x, p)], c(x, p) if c.n_out() > 1 else [c(x, p)]):
                assert np.array_equal(np.array(a), np.array(b))
    code = subprocess.run([sys.executable, "-c", "import casadi as ca, sys; sys.path[:0] = [sys.argv[1]]; "
                           "from test_cache import _helpers; from blindgrasp.solver import cache; "
                           "cache.compiled(_helpers(), 't'); print(cache.stats['compiles'])", str(Path(__file__).parent)],
                          capture_output=True, text=True, env={**os.environ, "BLINDGRASP_CACHE_DIR": str(cache_dir)})
    assert code.stdout.strip() == "0", code.stderr


def test_compiled_helpers_without_a_compiler_run_on_the_vm(cache_dir, monkeypatch):
    monkeypatch.setenv("CC", str(cache_dir / "no-such-cc"))
    functions = _helpers()
    with pytest.warns(RuntimeWarning, match="test helpers: compiling failed .*no C compiler.*virtual machine"):
        got = cache.compiled(functions, "test helpers")
    assert got == functions


def test_a_function_at_its_own_level_is_the_one_the_wrapper_calls():
    """at_level puts GCC's optimize attribute on the body that the exported function calls, and only
    there; a name the code does not have is an error, not silently no attribute."""
    gen = ca.CodeGenerator("t.c", {"with_header": False})
    for f in _helpers():
        gen.add(f)
    code = gen.dump()
    out = cache.at_level(code, "helper_z", "O0")
    assert out.count('__attribute__((optimize("O0")))') == 1
    body = re.search(r"int helper_z\(const casadi_real\*\* arg[^{]*\{\s*return (casadi_f\d+)\(", code).group(1)
    assert re.search(rf'optimize\("O0"\)\)\)\n#endif\nstatic int {body}\(', out)
    assert cache.jacobian_at_level(code, "helper_z", ("-O0",)) == code          # nothing below -O0
    assert 'optimize("O1")' in cache.jacobian_at_level(code, "helper_z", ("-O3",))
    with pytest.raises(ValueError, match="no_such: no generated function"):
        cache.at_level(code, "no_such", "O0")


def test_paper_2d_compiled_equals_virtual_machine(scenario_dir, cache_dir):
    """The whole paper_2d run (every state, diagnostic and quadrature on the 6 s grid)."""
    results = {}
    for jit in (False, True):
        prepared = prepare(Scenario.load(scenario_dir / "paper_2d.yaml", [f"solver.jit={str(jit).lower()}",
                                                                          "solver.engine=idas"]))
        n = prepared.problem.n_samples - 1
        F = prepared.simulator.integrator(prepared.problem.stop_time / n, n, wait=True)
        assert cache.is_compiled(F) == jit
        results[jit] = prepared.simulate()
    vm, compiled = results[False], results[True]
    assert vm.ok and compiled.ok and len(vm.time) == len(compiled.time) == 1201
    for name, col in vm.columns.items():
        scale = max(1.0, np.nanmax(np.abs(col), initial=0.0))
        np.testing.assert_allclose(compiled[name], col, rtol=0, atol=1e-12 * scale, equal_nan=True, err_msg=name)


def test_cli_run_fills_the_cache_for_the_next(scenario_dir, cache_dir, tmp_path_factory):
    """The background compile outlives the command that started it; the next command loads it."""
    out = tmp_path_factory.mktemp("run")
    cmd = [sys.executable, "-m", "blindgrasp.cli", "run", str(scenario_dir / "paper_2d.yaml"), "-o", str(out),
           "--set", "simulation.stop_time=0.2", "--set", "solver.engine=idas"]     # CasADi's IDAS, cached
    done = subprocess.run(cmd, capture_output=True, text=True)
    # 0.2 s does not settle (exit status 1, not_settled); the run itself is complete
    assert done.returncode == 1 and json.loads((out / "summary.json").read_text())["outcome"] == "not_settled", \
        done.stderr
    deadline = time.monotonic() + 120
    while not dae_entries(cache_dir) and time.monotonic() < deadline:
        time.sleep(0.1)
    [manifest] = dae_entries(cache_dir)
    check = ("import sys; from blindgrasp.runner import prepare; from blindgrasp.scenario import Scenario;"
             "from blindgrasp.solver import cache; p = prepare(Scenario.load(sys.argv[1]));"
             "F = p.simulator.integrator(0.005, 10); print(cache.is_compiled(F), cache.stats['hits'])")
    probe = subprocess.run([sys.executable, "-c", check, str(scenario_dir / "paper_2d.yaml")],
                           capture_output=True, text=True)
    assert probe.stdout.split() == ["True", "1"], probe.stderr
    assert dae_entries(cache_dir) == [manifest]


def test_a_compile_the_run_waits_for_is_announced_once(scenario_dir, cache_dir, tmp_path_factory):
    """A first run of a structure compiles its IDA driver before integrating (tens of seconds for
    paper_3d): it says so on stderr before it starts; the next run loads it and says nothing."""
    notes = []
    for k in range(2):
        out = tmp_path_factory.mktemp(f"run{k}")
        cmd = [sys.executable, "-m", "blindgrasp.cli", "run", str(scenario_dir / "paper_2d.yaml"), "-o", str(out),
               "--set", "simulation.stop_time=0.05"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        assert done.returncode == 1, done.stderr                  # 0.05 s: not settled, complete
        notes.append([line for line in done.stderr.splitlines() if line.startswith("note: ")])
    assert notes[0] == [f"note: the DAE's IDA driver with its event search: generating and compiling C code, "
                        f"once for this structure (cached in {cache_dir})"]
    assert notes[1] == []


# -- CSV -----------------------------------------------------------------------------------------
def test_csv_reads_back_the_same_numbers(tmp_path):
    rng = np.random.default_rng(1)
    n = CSV_BLOCK + 501                              # more than one block of rows
    special = np.array([0.0, -0.0, 6.0, 0.1, 1 / 3, 1e-300, -1e300, np.nan, np.inf, -np.inf,
                        123456789012345.0, 2.0 ** -1074])
    a = rng.standard_normal(n) * 10.0 ** rng.integers(-15, 15, n)
    a[: special.size] = special
    cols = {"time": np.arange(n) * 0.005, "x[1]": a, "b": -a[::-1].copy(), 'q"uote': np.full(n, np.pi)}
    result = Result(cols["time"], cols)
    path = write_csv(result, tmp_path / "r.csv", ["x[1]"])
    back = read_csv(path)
    assert list(back) == ["time", "x[1]", "b", 'q"uote']      # time first, the states, the rest sorted
    for name, col in cols.items():
        expect = np.array([float(f"{v:.15g}") for v in col])
        assert np.array_equal(back[name], expect, equal_nan=True), name
    assert np.isnan(back["x[1]"][7]) and back["x[1]"][8] == np.inf and np.signbit(back["x[1]"][1])
    with open(path, newline="") as fh:                          # quoted headers, one row per sample
        rows = list(csv.reader(fh))
    assert path.read_text().splitlines()[0] == '"time","x[1]","b","q""uote"'
    assert len(rows) == n + 1 and rows[1][:3] == ["0", "0", f"{-a[-1]:.15g}"]


def test_csv_empty_result(tmp_path):
    path = write_csv(Result(np.zeros(0), {"time": np.zeros(0), "x": np.zeros(0)}), tmp_path / "e.csv", ["x"])
    assert path.read_bytes() == b'"time","x"\r\n'
    assert read_csv(path)["x"].size == 0
