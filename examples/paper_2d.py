"""The paper's 2-D blind grasp (scenarios/paper_2d.yaml) built in Python: components, connections,
a Problem; then run once, print the judged quantities and plot the paper's Fig. 4.

    python examples/paper_2d.py [-o OUT_DIR] [--set tip1.r=0.015 ...] [--yaml FILE]

`--set NAME=VALUE` overrides a parameter by its flattened name (see `prepared.parameters`);
the controller's knowledge (finger kinematics, tip radii) is bound to the plant, so it follows.
`--yaml FILE` also writes the system out as a scenario file (`blindgrasp run FILE` runs it).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import yaml

from blindgrasp.components import BlindGraspController, PlanarFinger, RigidObject2D, SoftTip, System
from blindgrasp.solver import InitialSpec, Problem, SolverOptions, prepare

deg = math.radians


def build() -> System:
    """Tables I-II; finger 1 (3 links) left at O = (0, 0), finger 2 (2 links, mirrored) at (L, 0)."""
    s = System("paper_2d")
    f1 = s.add(PlanarFinger("finger1", lengths=[0.065, 0.039, 0.026], masses=[0.045, 0.025, 0.015],
                            inertias=[1.584e-5, 3.169e-6, 8.450e-7], base=[0.0, 0.0], handedness=1))
    f2 = s.add(PlanarFinger("finger2", lengths=[0.065, 0.065], masses=[0.045, 0.040],
                            inertias=[1.584e-5, 1.408e-5], base=[0.063, 0.0], handedness=-1))
    tip1 = s.add(SoftTip("tip1", r=0.010, k=3.0e5, c=1000.0, alpha=50.0))
    tip2 = s.add(SoftTip("tip2", r=0.020, k=3.0e5, c=500.0, alpha=50.0))
    obj = s.add(RigidObject2D("object", M=0.040, I=1.248e-5, l1=0.013, l2=0.023, h=0.050,
                              theta0=deg(-15)))
    # It knows the fingers (and, through the connections, the tips on them): no copies of their data.
    ctrl = s.add(BlindGraspController("controller", fingers=[f1, f2], f_d=1.0, c=[0.006, 0.006],
                                      gamma_M=0.01, gamma_N=[0.001, 0.001], M_hat0=0.010))
    s.connect(f1["tip"], tip1["frame_a"])
    s.connect(tip1["frame_b"], obj["surface1"])
    s.connect(f2["tip"], tip2["frame_a"])
    s.connect(tip2["frame_b"], obj["surface2"])
    s.connect(f1["sensor"], ctrl["sensor1"])
    s.connect(f2["sensor"], ctrl["sensor2"])
    s.connect(ctrl["torque1"], f1["torque"])
    s.connect(ctrl["torque2"], f2["torque"])
    return s


def problem() -> Problem:
    """Tips just touching at t = 0: the object's x and finger 2's second joint are solved for."""
    initial = InitialSpec(
        values={"finger1.q[1]": deg(-35), "finger1.q[2]": deg(65), "finger1.q[3]": deg(35),
                "finger2.q[1]": deg(-40), "object.x[2]": 0.10, "object.theta": 0.0},
        free={"object.x[1]": 0.03, "finger2.q[2]": deg(60)},
        conditions=["tip1.dx", "tip2.dx"])
    return Problem("paper_2d", build, initial, SolverOptions(jit=True), stop_time=6.0,
                   output_interval=0.005, source="examples/paper_2d.py",
                   description="Paper Sec. V: 2-D blind grasp, non-parallel object (theta0 = -15 deg)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="out/example_paper_2d", help="output directory")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="parameter override by flattened name, e.g. tip1.r=0.015")
    ap.add_argument("--yaml", help="also write the system as a scenario file")
    args = ap.parse_args(argv)
    pb = problem()
    if args.yaml:
        Path(args.yaml).write_text(yaml.safe_dump(pb.to_dict(), sort_keys=False, default_flow_style=None))
    prepared = prepare(pb)
    overrides = {k: float(v) for k, _, v in (s.partition("=") for s in args.set)}
    result = prepared.simulate(overrides or None)
    print(result)
    print(f"status: {result.status} {result.message}".rstrip())
    print(f"min normal force over t > 0: {min(result['f1'][1:].min(), result['f2'][1:].min()):.4f} N")
    for name in ("delta_f1", "delta_f2", "delta_lambda1", "delta_lambda2", "delta_M", "delta_N1",
                 "delta_N2", "S", "dY", "theta"):
        print(f"final {name} = {result[name][-1]:.3e}")
    for m in result.mismatches:
        print(f"model mismatch: {m['name']} = {m['value']:g}, plant {m['plant']} = {m['plant_value']:g}")
    out = Path(args.output)
    from blindgrasp.plots import fig4      # the face's figure
    title = "paper_2d built in Python" + (f" ({', '.join(args.set)})" if args.set else "")
    print(f"wrote {fig4(result, out / 'fig4.png', title)}")
    return 0 if result.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
