"""Benchmark (not a test): the MuJoCo plant + the controller FMU against the monolithic IDAS run.

    python -m blindgrasp.bench.mujoco [SCENARIO.yaml] [--step H] [--max-step DT ...] [--repeat R]

For paper_2d over its horizon: the compile cache warmed by the reference run (bench/check.py, as
`blindgrasp run`); then, in R interleaved pairs, the monolithic integration (Prepared.simulate) and
Gauss-Seidel with the MuJoCo plant (cosim/mujoco_plant.py) and the exported controller FMU (FMI 2)
at communication step H with MuJoCo steps of at most DT; both timed as their own calls (the MuJoCo
model and the FMU built before the clock starts). Checked before anything is printed: the monolithic
run is blindgrasp run's (theta(T) the reference's), the MuJoCo loop reached T with both tips pressing
and its final normal forces within 5 % of the monolithic run's (the issue's acceptance); otherwise
the bench refuses (exit status 3). Printed: wall seconds per simulated second of each, their ratio
(min and median of the pairs), microseconds per communication step, and how much of it is MuJoCo's
mj_step (timed inside the slave).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from blindgrasp.bench.check import Refused, check_simulated, pairs, ratio, refusing, warm
from blindgrasp.cosim import FmuSlave, GaussSeidel, controller_connections
from blindgrasp.cosim.mujoco_plant import MujocoSlave
from blindgrasp.cosim_report import controller_fmu
from blindgrasp.fmu.controller import controller_of

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"


class _Timed(MujocoSlave):
    """The MuJoCo slave with the time spent in its do_step summed."""

    stepping = 0.0

    def do_step(self, t, h):
        t0 = time.perf_counter()
        super().do_step(t, h)
        self.stepping += time.perf_counter() - t0


@refusing
def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m blindgrasp.bench.mujoco", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--step", type=float, default=2.5e-4, help="communication step [s] (default 2.5e-4)")
    ap.add_argument("--max-step", type=float, action="append", help="longest MuJoCo step [s] (repeatable; default 5e-5)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    prepared, reference, ref, _ = warm(args.scenario)
    problem = prepared.problem
    T = problem.stop_time
    system = problem.build()
    fmu = controller_fmu(problem, 2)
    pairs_ = controller_connections(system, "plant", controller_of(system).name)
    f_ref = [float(reference[f"tip{k}.f"][-1]) for k in (1, 2)]

    def monolithic():
        t0 = time.perf_counter()
        m = prepared.simulate()
        s = time.perf_counter() - t0
        check_simulated(ref, "monolithic Prepared.simulate", m, compiled=problem.solver.jit or None)
        return s

    for dt in args.max_step or [5e-5]:
        plant = _Timed(problem, args.step, max_step=dt)
        master = GaussSeidel([plant, FmuSlave(fmu, "controller")], pairs_, args.step, order=["plant", "controller"])
        stepping = []

        def mujoco_loop():
            plant.stepping = 0.0
            t0 = time.perf_counter()
            co = master.run(T)
            s = time.perf_counter() - t0
            if co.status != "ok" or abs(co.time[-1] - T) > 1e-9 * T:
                raise Refused(f"MuJoCo loop: ended {co.status} at t = {co.time[-1]:g} s ({co.message})")
            for k in (1, 2):
                f = float(co[f"tip{k}.f"][-1])
                if not abs(f - f_ref[k - 1]) < 0.05 * f_ref[k - 1]:
                    raise Refused(f"MuJoCo loop: final f{k} = {f:.4g} N, the monolithic run's {f_ref[k - 1]:.4g} N "
                                  "(more than 5 % apart): not the grasp; no figure is printed")
            stepping.append(plant.stepping)
            return s

        mujoco_loop()                              # warm: the FMU loaded, MuJoCo's buffers allocated
        stepping.clear()
        tm, tb = pairs(mujoco_loop, monolithic, args.repeat)
        n = int(round(T / args.step))
        print(f"{problem.name}, {T:g} s, h = {args.step:g} s, MuJoCo step {plant.plant.timestep:.3g} s "
              f"({plant.plant.substeps} substeps): MuJoCo + FMU {min(tm) / T * 1e3:.0f} ms per simulated s, "
              f"monolithic IDAS {min(tb) / T * 1e3:.1f} ms per simulated s; MuJoCo loop / monolithic: "
              f"{ratio(tm, tb)}; {min(tm) / n * 1e6:.0f} us per communication step, of which mj_step "
              f"{min(stepping) / n * 1e6:.0f} us", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
