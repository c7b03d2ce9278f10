"""Benchmark (not a test): cost of one controller round trip through the exported FMU.

    python -m blindgrasp.bench.fmu [SCENARIO.yaml] [--iterations N] [--repeat R]

Builds, in a temporary directory, the scenario's BlindGraspController FMU and a trivial
feedthrough FMU (``export_feedthrough``, u = y) with as many inputs as the controller; both as
FMI 2 and FMI 3 Co-Simulation. Per FMU it measures, in one process, the mean microseconds of

    setReal(inputs) + doStep + getReal(outputs)        (FMI 3: setFloat64 / getFloat64)

through fmpy over N iterations (best of R runs, interleaved between the FMUs), with the same numbers of values set and read for
both FMUs (all inputs; as many outputs as the controller has), and prints the ratio
controller / feedthrough: what evaluating the law adds to the co-simulation overhead. For
reference it also prints one direct call of the CasADi law from Python, and the same round trip
through raw ctypes with preallocated arrays (no fmpy argument conversion), which shows the
cost of the FMU calls themselves.
"""
from __future__ import annotations

import argparse
import ctypes
import tempfile
import time
from ctypes import POINTER, byref, c_bool, c_double, c_uint
from pathlib import Path

import casadi as ca
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from blindgrasp.scenario import Scenario

from blindgrasp.fmu.controller import controller_of, controller_spec, export_controller
from blindgrasp.fmu.export import export_feedthrough

DEFAULT = Path(__file__).resolve().parents[2] / "scenarios" / "paper_2d.yaml"
VR_Y, VR_U = 1, 1001
N_SAMPLES = 64          # distinct joint states cycled through (the same for every FMU)


def best_of(repeat: int, iterations: int, fn) -> float:
    """Best mean time of fn() over `repeat` runs of `iterations` calls, in microseconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(iterations)
        best = min(best, time.perf_counter() - t0)
    return best / iterations * 1e6


class Instance:
    """An fmpy slave in Step Mode, initialised with the first sample as inputs."""

    def __init__(self, path: Path, unzipdir: Path, version: int, y0):
        md = read_model_description(str(path))
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.v = version
        self.fmu = cls(guid=md.guid, unzipDirectory=str(unzipdir),
                       modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            self.fmu.setReal(list(range(VR_Y, VR_Y + len(y0))), list(y0))
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
            self.fmu.setFloat64(list(range(VR_Y, VR_Y + len(y0))), list(y0))
        self.fmu.exitInitializationMode()
        self.clock = [0.0]  # the FMU's time, shared by both loops: each step starts where the last ended

    def fmpy_loop(self, samples: list[list[float]], n_out: int, h: float):
        vr_y = list(range(VR_Y, VR_Y + len(samples[0])))
        vr_u = list(range(VR_U, VR_U + n_out))
        fmu, m = self.fmu, len(samples)
        set_, get = (fmu.setReal, fmu.getReal) if self.v == 2 else (fmu.setFloat64, fmu.getFloat64)
        step = fmu.doStep
        clock = self.clock

        def run(n):
            t = clock[0]
            for k in range(n):
                set_(vr_y, samples[k % m])
                step(t, h)
                get(vr_u)
                t += h
            clock[0] = t
        return run

    def ctypes_loop(self, samples: list[list[float]], n_out: int, h: float):
        """Same round trip, calling the shared library directly with preallocated arrays."""
        ny, m = len(samples[0]), len(samples)
        dll, comp = self.fmu.dll, self.fmu.component
        vr_y = (c_uint * ny)(*range(VR_Y, VR_Y + ny))
        vr_u = (c_uint * n_out)(*range(VR_U, VR_U + n_out))
        vals = [(c_double * ny)(*s) for s in samples]
        out = (c_double * n_out)()
        clock = self.clock
        if self.v == 2:
            set_, step, get = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
            for f in (set_, get):
                f.argtypes, f.restype = [ctypes.c_void_p, POINTER(c_uint), ctypes.c_size_t, POINTER(c_double)], int
            step.argtypes, step.restype = [ctypes.c_void_p, c_double, c_double, ctypes.c_int], int

            def run(n):
                t, rc = clock[0], 0
                for k in range(n):
                    rc |= set_(comp, vr_y, ny, vals[k % m])
                    rc |= step(comp, t, h, 1)
                    rc |= get(comp, vr_u, n_out, out)
                    t += h
                clock[0] = t
                assert rc == 0
            return run

        set_, step, get = dll.fmi3SetFloat64, dll.fmi3DoStep, dll.fmi3GetFloat64
        for f in (set_, get):
            f.argtypes = [ctypes.c_void_p, POINTER(c_uint), ctypes.c_size_t, POINTER(c_double), ctypes.c_size_t]
            f.restype = int
        step.argtypes = [ctypes.c_void_p, c_double, c_double, c_bool] + [POINTER(c_bool)] * 3 + [POINTER(c_double)]
        step.restype = int
        ev, term, early, last = c_bool(), c_bool(), c_bool(), c_double()
        pev, pterm, pearly, plast = byref(ev), byref(term), byref(early), byref(last)

        def run3(n):
            t, rc = clock[0], 0
            for k in range(n):
                rc |= set_(comp, vr_y, ny, vals[k % m], ny)
                rc |= step(comp, t, h, True, pev, pterm, pearly, plast)
                rc |= get(comp, vr_u, n_out, out, n_out)
                t += h
            clock[0] = t
            assert rc == 0
        return run3

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT))
    ap.add_argument("--iterations", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    sc = Scenario.load(args.scenario)
    ctrl = controller_of(sc.build())
    spec = controller_spec(ctrl)
    ny, nu = len(spec.inputs), len(spec.outputs)
    h = sc.model.simulation.output_interval
    rng = np.random.default_rng(0)
    samples = rng.uniform(-1.0, 1.0, (N_SAMPLES, ny))   # angles [rad] and velocities [rad/s]
    sample_lists = [[float(x) for x in s] for s in samples]
    p = np.array(ctrl.parameter_vector())
    q_idx = [k for _, k in spec.captured]
    c = samples[0][q_idx]

    print(f"scenario {sc.source}: controller with {ny} inputs, {nu} outputs, {len(p)} parameters")
    print(f"round trip = set {ny} inputs + doStep + get {nu} outputs; mean of {args.iterations} "
          f"iterations, best of {args.repeat}")

    law = ctrl.law
    law(samples[0], p, c)

    def direct(n):
        for i in range(n):
            law(samples[i % N_SAMPLES], p, c)
    t_law = best_of(args.repeat, args.iterations, direct)
    dm = [ca.DM(s) for s in samples]
    p_dm, c_dm = ca.DM(p), ca.DM(c)

    def direct_dm(n):
        for i in range(n):
            law(dm[i % N_SAMPLES], p_dm, c_dm)
    t_law_dm = best_of(args.repeat, args.iterations, direct_dm)
    print(f"\ndirect CasADi call ctrl.law(y, p, c) from Python: {t_law:8.2f} us (numpy args), "
          f"{t_law_dm:8.2f} us (DM args)")

    with tempfile.TemporaryDirectory(prefix="blindgrasp_bench_") as tmp:
        root = Path(tmp)
        for v in (2, 3):
            ctrl_path = export_controller(sc.problem(), root / f"controller{v}.fmu", v)
            ft_path = export_feedthrough(root / f"feedthrough{v}.fmu", ny, v)
            insts = {name: Instance(path, Path(extract(str(path), str(root / f"{name}{v}"))), v, samples[0])
                     for name, path in (("controller", ctrl_path), ("feedthrough", ft_path))}
            try:
                loops = {(kind, name): getattr(inst, f"{kind}_loop")(sample_lists, nu, h)
                         for kind in ("fmpy", "ctypes") for name, inst in insts.items()}
                for loop in loops.values():
                    loop(1000)  # warm-up
                rows = dict.fromkeys(loops, float("inf"))
                for _ in range(args.repeat):  # interleaved, so that load changes hit all alike
                    for key, loop in loops.items():
                        rows[key] = min(rows[key], best_of(1, args.iterations, loop))
            finally:
                for inst in insts.values():
                    inst.close()
            api = "setReal/doStep/getReal" if v == 2 else "setFloat64/doStep/getFloat64"
            print(f"\nFMI {v}.0 ({api})")
            print(f"  {'':24s} {'controller':>12s} {'feedthrough':>12s} {'ratio':>7s}")
            for kind, label in (("fmpy", "through fmpy [us]"), ("ctypes", "raw ctypes [us]")):
                a, b = rows[kind, "controller"], rows[kind, "feedthrough"]
                print(f"  {label:24s} {a:12.2f} {b:12.2f} {a / b:7.2f}")
            print(f"  law cost inside the FMU (ctypes controller - feedthrough): "
                  f"{rows['ctypes', 'controller'] - rows['ctypes', 'feedthrough']:.2f} us")


if __name__ == "__main__":
    main()
