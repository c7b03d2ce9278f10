"""Memory-safety check of the generated FMI wrappers (a script, not a test).

Builds a toy FMU (FMI 2 and 3) from sources together with a C driver
(templates/harness_fmi{2,3}.c) that runs N instantiate/init/step/terminate/free
cycles plus every misuse the wrapper defends against (NULL pointers, unknown
VRs, NaN/inf, wrong call order, '%' in messages, very long instance names), and runs it

  1. compiled with -fsanitize=address,undefined (LeakSanitizer included), and
  2. under valgrind --leak-check=full, when valgrind is installed.

    python -m blindgrasp.bench.asan [--cycles 10000] [--no-valgrind] [--scenario scenarios/paper_2d.yaml]

Exit status 0 when every run is clean.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca

from blindgrasp.fmu import codegen
from blindgrasp.fmu.export import export_function
from blindgrasp.fmu.spec import FmuSpec, FmuVariable

SANITIZE = ("-g", "-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined", "-fno-sanitize-recover=all")
PLAIN = ("-g", "-O1")


def toy() -> tuple[ca.Function, FmuSpec]:
    y, p, c = ca.SX.sym("y", 3), ca.SX.sym("p", 2), ca.SX.sym("c", 1)
    u = ca.vertcat(p[0] * ca.sin(y[0]) + c[0] * y[1], y[0] * y[1] - p[1], ca.sqrt(y[2] ** 2 + 1))
    spec = FmuSpec(
        model_name="AsanToy",
        description="toy law for the sanitizer run",
        inputs=[FmuVariable("q[1]", unit="rad"), FmuVariable("q[2]", unit="rad", start=0.5), FmuVariable("f", unit="N")],
        # '%' in a name ends up in log messages: checks the escaping for printf-like loggers
        outputs=[FmuVariable("tau%s%n[1]", unit="N.m"), FmuVariable("tau[2]"), FmuVariable("norm")],
        parameters=[FmuVariable("k", start=2.0), FmuVariable("offset", start=0.1)],
        captured=[(FmuVariable("q2_0"), 1)],
        default_experiment=(0.0, 1.0, 0.01),
    )
    return ca.Function("asan_toy", [y, p, c], [u]), spec


def controller(scenario: str) -> tuple[ca.Function, FmuSpec]:
    """The blind-grasp controller of a scenario: the law and spec export_controller uses."""
    from blindgrasp.scenario import Scenario

    from blindgrasp.fmu.controller import controller_of, controller_spec

    ctrl = controller_of(Scenario.load(scenario).build())
    return ctrl.law, controller_spec(ctrl)


def build_driver(work: Path, fmi_version: int, flags: tuple[str, ...], out: Path, law=None) -> Path:
    fn, spec = law or toy()
    src = work / f"fmi{fmi_version}" / "sources"
    if not src.exists():
        import zipfile

        fmu = export_function(fn, spec, work / f"toy{fmi_version}.fmu", fmi_version, compile=False)
        zipfile.ZipFile(fmu).extractall(src.parent)
    harness = f"harness_fmi{fmi_version}.c"
    (src / harness).write_text((codegen.TEMPLATES / harness).read_text())
    files = [harness, codegen.wrapper_name(fmi_version)]  # the wrapper #includes core and law
    cmd = [codegen.compiler(), "-std=c99", *flags, f"-I{src}", "-o", str(out), *(str(src / f) for f in files), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"building the driver failed:\n{' '.join(cmd)}\n{proc.stderr}")
    return out


def run(label: str, cmd: list[str], env: dict[str, str]) -> bool:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **env})
    dt = time.perf_counter() - t0
    ok = proc.returncode == 0
    print(f"[{'PASS' if ok else 'FAIL'}] {label} ({dt:.1f} s): {proc.stdout.strip()}")
    if not ok or "ERROR SUMMARY" in proc.stderr:
        tail = "\n".join(proc.stderr.strip().splitlines()[-40:])
        print(("    " + tail.replace("\n", "\n    ")) if tail else "    (no stderr)")
    return ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=10_000)
    ap.add_argument("--valgrind-cycles", type=int, default=2_000)
    ap.add_argument("--no-valgrind", action="store_true")
    ap.add_argument("--scenario", help="check the controller FMU of this scenario instead of the toy law")
    args = ap.parse_args(argv)
    law = controller(args.scenario) if args.scenario else None

    ok = True
    with tempfile.TemporaryDirectory(prefix="blindgrasp_asan_") as tmp:
        work = Path(tmp)
        for v in (2, 3):
            exe = build_driver(work, v, SANITIZE, work / f"asan{v}", law)
            model = (law or toy())[1].model_name
            ok &= run(f"{model} FMI {v} ASan+UBSan, {args.cycles} cycles", [str(exe), str(args.cycles)],
                      {"ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:strict_string_checks=1",
                       "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
            if args.no_valgrind:
                continue
            if shutil.which("valgrind") is None:
                print(f"[SKIP] FMI {v} valgrind: not installed")
                continue
            exe = build_driver(work, v, PLAIN, work / f"plain{v}", law)
            ok &= run(f"{model} FMI {v} valgrind memcheck, {args.valgrind_cycles} cycles",
                      ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full",
                       "--errors-for-leak-kinds=definite,indirect,possible", "--show-leak-kinds=definite,indirect",
                       str(exe), str(args.valgrind_cycles)], {})
    print("all clean" if ok else "PROBLEMS FOUND")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
