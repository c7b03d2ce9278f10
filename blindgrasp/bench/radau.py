"""Benchmark (not a test): the paper's 2-D scenario, monolithic IDAS vs scipy's Radau on the same
flattened equations reduced to an ODE, run in the same process.

    python -m blindgrasp.bench.radau [SCENARIO.yaml] [--stop T] [--repeat N] [--radau-repeat N] [--expect THETA]

First the compile cache is warmed (the DAE compiled or loaded) by the reference run: Prepared.simulate,
the code path of `blindgrasp run`. Then, in interleaved pairs: the whole Prepared.simulate
(integration + outputs, Result.stats), the IDAS integrator alone on the SX VM and compiled
(Simulator.integrator over the run's grid, time scale u = 1 on every interval), and scipy's Radau
at the same tolerances. Every timed run's theta(T) is checked against the reference (bench/check.py)
before anything is printed; a mismatch refuses with exit status 3 (--expect THETA: check against
that value too, e.g. a figure quoted elsewhere).

Printed: one-time setup (build + flatten; the integrators' construction / loading), each run's
wall time (min and median), IDAS steps, speed against real time, and the ratios of the pairs.
"""
from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from blindgrasp.bench.check import Reference, check_simulated, pairs, ratio, refusing, warm
from blindgrasp.solver.initialize import consistent_state

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"


def reduced_ode(flat):
    """x' = f(x, p) with z eliminated: the algebraic equations are affine in z, 0 = A(x) z + b(x)."""
    A = ca.jacobian(flat.alg, flat.z)
    b = ca.substitute(flat.alg, flat.z, ca.DM.zeros(flat.z.numel()))
    z = -ca.solve(A, b)
    xdot = ca.substitute(flat.ode, flat.z, z)
    return (ca.Function("f", [flat.x, flat.p], [xdot]),
            ca.Function("f_jac", [flat.x, flat.p], [ca.jacobian(xdot, flat.x)]))


class Timed:
    """One thing timed: its label, and its seconds and theta(T) per call (checked, then printed)."""

    def __init__(self, label, run):
        self.label, self.run, self.times, self.thetas, self.steps = label, run, [], [], None

    def __call__(self) -> float:
        seconds, theta = self.run()
        self.times.append(seconds)
        self.thetas.append(theta)
        return seconds

    def line(self, T):
        best, med = min(self.times), statistics.median(self.times)
        steps = f"   {self.steps} steps" if self.steps is not None else ""
        return (f"{self.label:28} run {best * 1e3:9.2f} ms (median {med * 1e3:9.2f})   "
                f"{T / best:8.4g}x real time{steps}")


def idas(prepared, jit: bool, x0, z0, p, theta: int) -> Timed:
    """The raw integrator of the run's grid (Simulator.integrator: the run's DAE and quadratures),
    u = 1 on every interval."""
    pr, sim = prepared.problem, prepared.simulator
    M = pr.n_samples - 1
    restart = sim.hybrid is not None                        # as Simulator.run builds it: the same code
    t0 = time.perf_counter()
    F = sim.integrator(pr.stop_time / M, M, jit=jit, restart=restart, wait=True)   # compiled: loaded (warm)
    setup = time.perf_counter() - t0
    u = np.ones((1, M))

    def run():
        t = time.perf_counter()
        sol = F(x0=x0, z0=z0, p=p, u=u)
        seconds = time.perf_counter() - t
        timed.steps = int(F.stats()["nsteps"])
        return seconds, float(np.array(sol["xf"])[theta, -1])
    timed = Timed(f"IDAS {'compiled' if jit else 'SX VM'} (integrator)", run)
    timed.setup = setup
    return timed


def radau(prepared, x0, p, theta: int) -> Timed:
    from scipy.integrate import solve_ivp
    pr = prepared.problem
    f, jac = reduced_ode(prepared.flat)
    pv = ca.DM(p)
    rhs = lambda t, x: np.array(f(x, pv)).ravel()        # noqa: E731
    jf = lambda t, x: np.array(jac(x, pv))               # noqa: E731
    grid = np.linspace(0, pr.stop_time, pr.n_samples)

    def run():
        t = time.perf_counter()
        sol = solve_ivp(rhs, (0, pr.stop_time), x0, method="Radau", t_eval=grid, rtol=pr.solver.reltol,
                        atol=pr.solver.abstol, jac=jf)
        return time.perf_counter() - t, float(sol.y[theta, -1])
    return Timed("scipy Radau (same ODE)", run)


def simulated(prepared, ref: Reference) -> Timed:
    """The whole Prepared.simulate (integration and outputs: Result.stats['wall_time']), checked as
    a run: compiled when the scenario asks, reaching T."""
    def run():
        r = prepared.simulate()
        check_simulated(ref, "Prepared.simulate", r, compiled=prepared.problem.solver.jit or None)
        return r.stats["wall_time"], float(r.columns["object.theta"][-1])
    return Timed("Prepared.simulate (+ outputs)", run)


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--stop", "--horizon", dest="stop", type=float, help="horizon [s] (default: the scenario's)")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved pairs of the IDAS runs (default 5)")
    ap.add_argument("--radau-repeat", type=int, default=3,
                    help="pairs Radau / compiled IDAS (default 3; 0: no Radau, it takes ~20 s a run)")
    ap.add_argument("--expect", type=float, help="theta(T) [rad] to check against besides blindgrasp run's")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    overrides = [f"simulation.stop_time={args.stop}"] if args.stop else []
    prepared, _, ref, _ = warm(args.scenario, overrides)
    refs = [ref] + ([replace(ref, theta=args.expect, whose="--expect")] if args.expect is not None else [])
    flat, pr = prepared.flat, prepared.problem
    t_build = prepared.prepare_time
    theta = flat.x_names.index("object.theta")
    x0, z0, p = consistent_state(flat, flat.p_vector(None), pr.initial)
    vm, jit = idas(prepared, False, x0, z0, p, theta), idas(prepared, True, x0, z0, p, theta)
    whole, slow = simulated(prepared, ref), radau(prepared, x0, p, theta)
    vm_jit = pairs(vm, jit, args.repeat)
    whole_jit = pairs(whole, jit, args.repeat)
    radau_jit = pairs(slow, jit, args.radau_repeat)
    timings = (vm, jit, whole) + ((slow,) if args.radau_repeat else ())
    for timed in timings:
        for value in timed.thetas:
            for r in refs:
                r.check(timed.label, value)
    print(f"checked: theta({pr.stop_time:g} s) of every run timed = blindgrasp run's {ref.theta:.12g} rad "
          f"(to {ref.tol:.1e}: the run's steps x (reltol |theta| + abstol))"
          + (f" and --expect {args.expect:.12g}" if args.expect is not None else ""))

    n = pr.n_samples
    o = pr.solver
    print(f"scenario {pr.name}: {flat.x.numel()} states, {flat.z.numel()} algebraic, {flat.p.numel()} "
          f"parameters; horizon {pr.stop_time:g} s, {n} samples; reltol {o.reltol:g}, abstol {o.abstol:g}")
    print(f"build + flatten              {t_build:8.3f} s (once per structure)")
    print(f"integrator setup             SX VM {vm.setup:.3f} s, compiled {jit.setup:.3f} s "
          "(the cache warmed: loaded)")
    for timed in timings:
        print(timed.line(pr.stop_time))
    print(f"ratio IDAS SX VM / compiled:              {ratio(*vm_jit)}")
    print(f"ratio Prepared.simulate / IDAS compiled:  {ratio(*whole_jit)}")
    if args.radau_repeat:
        print(f"ratio scipy Radau / IDAS compiled:        {ratio(*radau_jit)}")
    print(f"(benchmark took {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
