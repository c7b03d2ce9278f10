"""Benchmark (not a test): the co-simulation against the monolithic integration, in one process.

    python -m blindgrasp.bench.cosim [SCENARIO.yaml] [--step H ...] [--stop T] [--method limex|idas ...]
                                     [--jacobian-every N ...] [--limex-rtol RTOL|fixed ...] [--repeat R]

For paper_2d over its horizon: the compile cache warmed first by the reference run (Prepared.simulate,
as `blindgrasp run`); then Gauss-Seidel with the Jacobian coupling (plant slave + the exported
controller FMU, FMI 2, extracted once into a work directory) at each step and plant method, warm
(built by a first short run), in R interleaved pairs with the monolithic IDAS integration
(Prepared.simulate: its wall time without building/compiling), once with GaussSeidel's fused loop
(the communication steps in C, cosim/fused.py: the default) and once on the Python path
(fused=False); the ratios are the pairs' (min and median). Checked before anything is printed
(bench/check.py): every monolithic run timed is blindgrasp run's (compiled, theta(T) the
reference's), every co-simulation reached T with theta within FOLLOWS of theta's excursion of the
monolithic samples, and the fused loop's theta is the Python path's bit for bit; otherwise the bench
refuses (exit status 3). Printed per run: wall time of the master's run (set-up and terminate
included), its ratio to the monolithic integration, the max error in theta against the monolithic
samples, microseconds per communication step, split into the plant step, the coupling's
directional derivatives (the controller FMU's, taken before each plant step, with the coupled
parameters), the controller's doStep, and the master (the rest: reading, setting, recording, and the
run's set-up: the FMU's instantiation, the plant's consistent start). The fused loop times its
parts with CLOCK_MONOTONIC (vDSO, no system call), the same split. For the LIMEX plant in C, its
counters over the run: columns of the extrapolation table a basic step (order control), right-hand
sides and Jacobians a communication step, basic steps halved and accepted unconverged.

The master's own overhead is also measured alone: the same connections between two slaves that do
nothing (outputs constant, do_step empty), microseconds per step (the Python path's).

Measured (paper_2d, 6 s, `--repeat 5`, three runs, 2 shared cores at load average 2.2-2.8;
docs/plant-fmu.md has the table): monolithic 13.8-13.9 ms. Jacobian coupling at 4 ms with the
plant's LIMEX step in C, its order control at the default rtol 1e-5, atol 1e-7 (the Jacobian kept
for two steps, the default), theta within 8.99e-5 rad: fused loop 27 ms = 1.55-1.93x (min of the
pairs; median 1.86-2.03x), 18.0 us a step (plant step 12.4, coupling derivatives 2.2, controller
doStep 0.2, master 3.1: ~0.5 in the loop, the rest the run's fixed ~4 ms of set-up: fmpy's
instantiation of the FMU, the plant's consistent start); 2.70 columns a basic step, 3.64
right-hand sides and 0.55 Jacobians a step (64 of the 1500 basic steps halved). At fixed order 6
(--limex-rtol fixed) the same run took 47-76 ms = 3.4-4.1x (9.14e-5 rad). 2 ms: 43 ms, 3.1x
median (1.26e-5 rad); 1 ms: 77-97 ms, 5.6-8.7x (1.47e-6 rad). The Python path: 122-140 ms,
~80-90 us a step. A min of pairs below the fastest-to-fastest ratio (27 / 13.8 = 1.96x) is a pair
whose monolithic run was slowed by the load (a pair even printed 0.29x): the median is the figure.
On the idle machine (load 0.2, `--step 4e-3 --repeat 3`) the monolithic run is faster, 12.8 ms, and
the same 27 ms (18.1 us a step) are 2.11-2.12x; J every step 33 ms = 2.59x.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from blindgrasp.bench.check import Refused, check_simulated, pairs, ratio, refusing, warm
from blindgrasp.cosim import FmuSlave, GaussSeidel, PlantSlave, Slave, controller_connections
from blindgrasp.cosim.coupling import JacobianCoupling
from blindgrasp.fmu.controller import export_controller

FOLLOWS = 0.05       # a co-simulation's |theta - monolithic| at the samples, at most, over theta's excursion

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"


class Idle(Slave):
    """A slave with the given variables that costs nothing: the master's overhead alone."""

    def __init__(self, name, inputs, outputs, feedthrough):
        super().__init__(name)
        self._inputs, self._outputs = list(inputs), list(outputs)
        self._feedthrough = feedthrough
        self._values = np.zeros(len(outputs))
        self._index = {n: k for k, n in enumerate(outputs)}

    def setup(self, t0):
        pass

    def set(self, values):
        pass

    def get(self, names):
        return self._values[: len(names)]

    def do_step(self, t, h):
        pass

    def feedthrough(self):
        return self._feedthrough


def master_overhead(connections, plant, controller, steps=20000) -> float:
    """us per step of GaussSeidel over Idle slaves with the closed loop's variables."""
    a = Idle(plant.name, plant.inputs, plant.outputs, plant.feedthrough())
    b = Idle(controller.name, controller.inputs, controller.outputs, controller.feedthrough())
    m = GaussSeidel([a, b], connections, 1e-3)
    m.run(100 * 1e-3)
    m = GaussSeidel([a, b], connections, 1e-3)
    r = m.run(steps * 1e-3)
    return r.stats["wall_time"] / steps * 1e6


def _checked(r, label, h, grid, theta_ref, bound) -> float:
    """max |theta - blindgrasp run's| of a co-simulation that reached the end; else Refused."""
    th = r["object.theta"][:: int(round(grid / h))]
    err = np.max(np.abs(th - theta_ref[: len(th)]))
    if r.status != "ok" or len(th) != len(theta_ref) or not err <= bound:
        raise Refused(f"co-simulation {label}: {r.status} at t = {r.time[-1]:g} s, max |theta - blindgrasp run's| "
                      f"= {err:.2e} rad (allowed {bound:.1e}: {FOLLOWS:g} of theta's excursion); no figure is printed")
    return err


def _line(r, fused, label, h, ratios, error) -> str:
    """The figures of the fastest run: wall, ratio, error, microseconds per step and their split."""
    n = max(r.stats["steps"], 1)
    wall, st, t_coupling = r.stats["wall_time"], r.stats["slave_time"], r.stats["coupling_time"]
    us = lambda t: f"{t / n * 1e6:.1f}"          # noqa: E731
    split = (f"per step {us(wall)} us (plant step {us(st['plant'] - t_coupling)}, coupling derivatives "
             f"{us(t_coupling)}, controller doStep {us(st['controller'])}, master + get/set + recording "
             f"{us(wall - st['plant'] - st['controller'])})")
    lx = r.stats.get("limex")
    if lx:
        split += (f"; LIMEX: {lx['columns'] / lx['basic steps']:.2f} columns a basic step, "
                  f"{lx['right-hand sides'] / n:.2f} right-hand sides and {lx['Jacobians'] / n:.2f} Jacobians a "
                  f"step, {lx['rejected']:g} basic steps halved, {lx['unconverged']:g} accepted unconverged")
    if not fused:
        return f"    the same on the Python path (fused=False): fastest {wall * 1e3:.0f} ms, {ratios}; {split}"
    return (f"  jacobian coupling, plant {label}, h = {h * 1e3:g} ms ({r.stats['fused_steps']} of {r.stats['steps']} "
            f"steps in the fused C loop): {r.status}, fastest {wall * 1e3:.0f} ms; co-simulation / monolithic: "
            f"{ratios}; max |theta error| {error:.2e} rad; {split}")


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--step", type=float, action="append", help="communication step [s] (default 4e-3, 2e-3, 1e-3)")
    ap.add_argument("--stop", type=float, help="horizon [s] (default: the scenario's)")
    ap.add_argument("--method", action="append", choices=PlantSlave.METHODS, help="plant integrator (default limex)")
    ap.add_argument("--jacobian-every", type=int, action="append",
                    help="limex: the plant's Jacobian every so many steps (default 1 and 2)")
    ap.add_argument("--limex-rtol", action="append", type=lambda v: None if v == "fixed" else float(v),
                    help="limex: the order control's rtol (atol rtol / 100), or 'fixed' (order 6); "
                         "default the plant slave's")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved pairs co-simulation / monolithic (default 3)")
    args = ap.parse_args(argv)
    steps = args.step or [4e-3, 2e-3, 1e-3]
    methods = args.method or ["limex"]
    over = [f"simulation.output_interval={max(steps)}"] + ([f"simulation.stop_time={args.stop}"] if args.stop else [])
    prepared, reference, ref, _ = warm(args.scenario, over)
    problem = prepared.problem

    def monolithic():
        m = prepared.simulate()
        check_simulated(ref, "monolithic Prepared.simulate", m, compiled=problem.solver.jit or None)
        monolithic.walls.append(m.stats["wall_time"])
        return m.stats["wall_time"]
    monolithic.walls = []
    theta_ref = reference["object.theta"]
    bound = FOLLOWS * np.ptp(theta_ref)
    lines = []
    connections = controller_connections(problem.build())
    with tempfile.TemporaryDirectory() as tmp:
        fmu = export_controller(problem, Path(tmp) / "controller.fmu", 2)
        rtols = args.limex_rtol or ["default"]
        variants = [(m, e, t) for m in methods for e in ((args.jacobian_every or [1, 2]) if m == "limex" else [1])
                    for t in (rtols if m == "limex" else ["default"])]
        for method, every, rtol in variants:
            tol = {} if rtol == "default" else {"limex_rtol": rtol, "limex_atol": (rtol or 0) / 100}
            plant = PlantSlave(problem, method=method, limex_jacobian_every=every, **tol)
            label = f"{method}" + (f" (J every {every}, " + ("fixed order" if plant.limex_tolerance is None else
                                                           "rtol %g, atol %g" % plant.limex_tolerance) + ")"
                                   if method == "limex" else "")
            for h in steps:
                theta = {}
                for fused in (True, False):
                    # extracted once (workdir): unzipping and removing the FMU at every run cost ~25 ms
                    # of this file system's time, the same for both paths and no part of the coupling
                    ctrl = FmuSlave(fmu, "controller", workdir=Path(tmp) / "controller")
                    coupling = JacobianCoupling(plant, ctrl, connections)
                    GaussSeidel([plant, ctrl], connections, h, fused=fused).run(10 * h)   # warm: build, compile
                    runs = []

                    def cosim():
                        before = plant.limex_stats
                        r = GaussSeidel([plant, ctrl], connections, h, fused=fused).run(problem.stop_time)
                        r.stats["coupling_time"] = coupling.time
                        if before is not None:
                            r.stats["limex"] = {k: v - before[k] for k, v in plant.limex_stats.items()}
                        runs.append(r)
                        return r.stats["wall_time"]
                    ratios = pairs(cosim, monolithic, args.repeat)
                    coupling.detach()
                    path = "fused loop in C" if fused else "Python path (fused=False)"
                    errors = [_checked(r, f"{label}, h = {h:g} s, {path}", h, max(steps), theta_ref, bound)
                              for r in runs]
                    r = min(runs, key=lambda r: r.stats["wall_time"])
                    theta[fused] = r["object.theta"]
                    lines.append(_line(r, fused, label, h, ratio(*ratios), max(errors)))
                if not np.array_equal(theta[True], theta[False]):
                    raise Refused(f"co-simulation {label}, h = {h:g} s: the fused loop's theta is not the Python "
                                  f"path's (max difference {np.max(np.abs(theta[True] - theta[False])):.1e} rad); "
                                  "no figure is printed")
        t_mono = min(monolithic.walls)
        print(f"{problem.name}: {problem.stop_time:g} s; monolithic integration fastest {t_mono * 1e3:.1f} ms, "
              f"median {np.median(monolithic.walls) * 1e3:.1f} ms ({len(reference.time)} samples, "
              f"{'compiled' if reference.stats['solver']['compiled'] else 'SX VM'}; every run's theta("
              f"{problem.stop_time:g} s) = blindgrasp run's {ref.theta:.10g} to {ref.tol:.1e})")
        print("\n".join(lines))
        plant = PlantSlave(problem)
        print(f"  master alone (idle slaves, same {len(connections)} connections): "
              f"{master_overhead(connections, plant, FmuSlave(fmu, 'controller')):.1f} us per step")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"(benchmark took {time.perf_counter() - t0:.0f} s)")
