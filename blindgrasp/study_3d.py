"""Where does the thin card's 3-D grasp fail? One factor at a time around the stiff card (Tables III-IV
tips and gains) and the softened one (Tables V-VI): contact height over the card's mass centre,
initial yaw, tip stiffness k, internal force f_d, spin model. The table in docs/derivation-3d.md
(sec. 8) and the comments of scenarios/paper_3d_card_stiff.yaml come from here.

    python -m blindgrasp.study_3d [--horizon 120] [--only stiff|soft] [--factors spin k ...] [--csv FILE]

Per run: the judged outcome with the friction limit off (the paper's rolling model: does the loop
settle and keep contact?), the smallest normal force, the friction |lambda|/f the rest state needs,
the roll swing (peak-to-peak of the plate's roll phi about the line through the contacts over the
last 10 % of the horizon) and its e-folding time (from the swing over the second and the last tenth
of the horizon), and the wall time. One prepared (compiled) system serves every numeric variant:
k, f_d are parameters, the pose is the initial specification; the spin model is structural.
"""
from __future__ import annotations

import argparse
import csv
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.outcome import judge

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
BASES = {"stiff": "paper_3d_card_stiff", "soft": "paper_3d_card"}
HEIGHT = 0.005          # the scenarios' contact height over the mass centre [m]
FACTORS = {             # factor -> values, the bases' own first (run once, as the height's)
    "height_mm": [5.0, 0.0, 2.0, 10.0],
    "yaw_deg": [10.0, 0.0, 20.0],
    "k": [3e9, 3e8, 1e8, 3e7, 3e5, 1e5],
    "f_d": [0.1, 0.05, 0.03, 0.01],
    "spin": ["viscous", "locked", "free"],
}
OWN = {"stiff": {"k": 3e9, "f_d": 0.1}, "soft": {"k": 1e5, "f_d": 0.01}}   # the bases' k and f_d


def yaw_quat(deg):
    a = math.radians(deg) / 2
    return [math.cos(a), 0.0, math.sin(a), 0.0]


def case(prepared, height_mm=5.0, yaw_deg=10.0, k=None, f_d=None):
    """Simulate one variant of a prepared base (its initial spec with the variant's pose)."""
    ini = prepared.problem.initial
    values = {**ini.values, "object.x[2]": ini.values["object.x[2]"] - HEIGHT + height_mm * 1e-3}
    values.update({f"object.quat[{j + 1}]": v for j, v in enumerate(yaw_quat(yaw_deg))})
    p = {}
    if k is not None:
        p.update({"tip1.k": k, "tip2.k": k})
    if f_d is not None:
        p["controller.f_d"] = f_d
    t0 = time.perf_counter()
    r = prepared.simulate(p, initial=replace(ini, values=values))
    return r, time.perf_counter() - t0


def measures(r, settings) -> dict:
    """The row of the table for one run."""
    s = judge(r, settings)
    t, c = r.time, r.columns
    row = {"outcome": s["outcome"], "t_end": s["contact_lost_at"] if s["contact_lost_at"] is not None
           else float(t[-1]) if len(t) else 0.0, "min_f": s["min_normal_force"]}
    if len(t) < 20 or s["outcome"] in ("contact_lost", "failed"):
        return {**row, "rest_friction": None, "roll_swing": None, "roll_efold_s": None,
                "psi_end_deg": None, "phi_end_deg": None}
    phi, T = np.asarray(c["phi"]), float(t[-1])
    swing = lambda a, b: float(np.ptp(phi[(t >= a * T) & (t <= b * T)]))
    early, late = swing(0.1, 0.2), swing(0.9, 1.0)
    tau = (0.8 * T / math.log(early / late)) if late > 0 and early > late else math.inf
    ratio = max(math.hypot(c[f"lambdaY{i}"][-1], c[f"lambdaZ{i}"][-1]) / c[f"f{i}"][-1] for i in (1, 2))
    return {**row, "rest_friction": ratio, "roll_swing": late, "roll_efold_s": tau,
            "psi_end_deg": math.degrees(c["psi"][-1]), "phi_end_deg": math.degrees(phi[-1])}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=120.0, help="stop time of every run [s]")
    ap.add_argument("--only", choices=list(BASES), help="one base only")
    ap.add_argument("--factors", nargs="*", choices=list(FACTORS), help="these factors only")
    ap.add_argument("--csv", help="write the table here too")
    args = ap.parse_args(argv)
    rows = []
    for base, name in BASES.items():
        if args.only and base != args.only:
            continue
        prepared = {}
        for factor, values in FACTORS.items():  # one factor at a time
            if args.factors and factor not in args.factors:
                continue
            for value in _variants(base, factor, values):
                spin = value if factor == "spin" else "viscous"
                if spin not in prepared:
                    sets = [f"simulation.stop_time={args.horizon}", "simulation.output_interval=0.02",
                            "simulation.on_contact_loss=stop"]
                    if spin != "viscous":
                        sets += [f"components.tip{i}.spin={spin}" for i in (1, 2)]
                    prepared[spin] = prepare(Scenario.load(SCENARIOS / f"{name}.yaml", overrides=sets))
                pr = prepared[spin]
                kw = {factor: value} if factor not in ("spin",) else {}
                r, wall = case(pr, **kw)
                settings = replace(pr.problem.judgement, friction_limit=None)
                row = {"base": base, "factor": factor, "value": value,
                       **measures(r, settings), "wall_s": round(wall, 1)}
                rows.append(row)
                print("  ".join(f"{k}={_fmt(v)}" for k, v in row.items()), flush=True)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


def _variants(base, factor, values):
    """The values to run: the height's all (its first is the base case), the others' all but the base's."""
    if factor == "height_mm":
        return values
    own = OWN[base].get(factor, values[0])
    return [v for v in values if v != own]


def _fmt(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


if __name__ == "__main__":
    main()
