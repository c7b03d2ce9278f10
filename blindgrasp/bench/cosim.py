"""Benchmark (not a test): the co-simulation against the monolithic integration, in one process.

    python -m blindgrasp.bench.cosim [SCENARIO.yaml] [--step H ...] [--stop T] [--method limex|idas ...]
                                     [--jacobian-every N ...] [--repeat R]

For paper_2d over its horizon: the compile cache warmed first by the reference run (Prepared.simulate,
as `blindgrasp run`); then Gauss-Seidel with the Jacobian coupling (plant slave + the exported
controller FMU, FMI 2) at each step and plant method, warm (built by a first short run), in R
interleaved pairs with the monolithic IDAS integration (Prepared.simulate: its wall time without
building/compiling); the ratios are the pairs' (min and median). Checked before anything is
printed (bench/check.py): every monolithic run timed is blindgrasp run's (compiled, theta(T) the
reference's), every co-simulation reached T with theta within FOLLOWS of theta's excursion of the
monolithic samples; otherwise the bench refuses (exit status 3). Printed per run: wall time of the master's run, its ratio to the fastest
monolithic integration, the max error in theta against the monolithic samples, microseconds per
communication step, split into the plant step, the coupling's directional derivatives (the
controller FMU's, taken before each plant step), the controller's doStep, and the master (the
rest: reading, setting, recording).

The master's own overhead is also measured alone: the same connections between two slaves that do
nothing (outputs constant, do_step empty), microseconds per step.

Measured (paper_2d, 6 s, 2 shared cores at load average ~3; docs/plant-fmu.md has the table):
monolithic 31.8 ms; Jacobian coupling at 4 ms with the plant's LIMEX step in C (the Jacobian kept
for two steps, the default): 84 ms = 2.65x, theta within 9.14e-5 rad, 56 us a step (plant step 28,
coupling derivatives 8, controller doStep 2, master + get/set + recording 19); 2 ms 5.3x (1.24e-5
rad), 1 ms 10.5x (1.50e-6 rad); the IDAS plant at 4 ms 11x. Master alone 7-9 us per step. The 3x
target is met at 4 ms: 2.65-2.82x in repeated runs (median of back-to-back pairs 2.66-2.75x).
Before (main): 16.1x with IDAS, 10.6x with the LIMEX graph, 285-433 us a step.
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


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--step", type=float, action="append", help="communication step [s] (default 4e-3, 2e-3, 1e-3)")
    ap.add_argument("--stop", type=float, help="horizon [s] (default: the scenario's)")
    ap.add_argument("--method", action="append", choices=PlantSlave.METHODS, help="plant integrator (default limex)")
    ap.add_argument("--jacobian-every", type=int, action="append",
                    help="limex: the plant's Jacobian every so many steps (default 1 and 2)")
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
        variants = [(m, e) for m in methods for e in ((args.jacobian_every or [1, 2]) if m == "limex" else [1])]
        for method, every in variants:
            plant = PlantSlave(problem, method=method, limex_jacobian_every=every)
            label = f"{method}" + (f" (J every {every})" if method == "limex" else "")
            for h in steps:
                ctrl = FmuSlave(fmu, "controller")
                coupling = JacobianCoupling(plant, ctrl, connections)
                GaussSeidel([plant, ctrl], connections, h).run(10 * h)       # warm: build, compile
                runs = []

                def cosim():
                    r = GaussSeidel([plant, ctrl], connections, h).run(problem.stop_time)
                    r.stats["coupling_time"] = coupling.time
                    runs.append(r)
                    return r.stats["wall_time"]
                ratios = pairs(cosim, monolithic, args.repeat)
                stride = int(round(max(steps) / h))
                errors = []
                for r in runs:           # what was timed is the grasp of `blindgrasp run`, coupled
                    th = r["object.theta"][::stride]
                    err = np.max(np.abs(th - theta_ref[: len(th)]))
                    errors.append(err)
                    if r.status != "ok" or len(th) != len(theta_ref) or not err <= bound:
                        raise Refused(f"co-simulation {label}, h = {h:g} s: {r.status} at t = {r.time[-1]:g} s, "
                                      f"max |theta - blindgrasp run's| = {err:.2e} rad (allowed {bound:.1e}: "
                                      f"{FOLLOWS:g} of theta's excursion); no figure is printed")
                r = min(runs, key=lambda r: r.stats["wall_time"])
                t_coupling = r.stats["coupling_time"]
                coupling.detach()
                n = max(r.stats["steps"], 1)
                wall = r.stats["wall_time"]
                st = r.stats["slave_time"]
                rest = wall - st["plant"] - st["controller"]
                us = lambda t: t / n * 1e6          # noqa: E731
                lines.append(
                    f"  jacobian coupling, plant {label}, h = {h * 1e3:g} ms: {r.status}, fastest {wall * 1e3:.0f} ms; "
                    f"co-simulation / monolithic: {ratio(*ratios)}; max |theta error| {max(errors):.2e} rad; "
                    f"per step {us(wall):.0f} us (plant step {us(st['plant'] - t_coupling):.0f}, coupling "
                    f"derivatives {us(t_coupling):.0f}, controller doStep {us(st['controller']):.0f}, "
                    f"master + get/set + recording {us(rest):.0f})")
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
