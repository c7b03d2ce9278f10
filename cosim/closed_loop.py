"""A problem co-simulated: the controller as an FMU, the rest as the IDAS plant slave.

The connections between the two come from the system's own connections: each
[<finger>.sensor, controller.sensor<i>] becomes <finger>.q[k], <finger>.qd[k] -> finger<i>.q[k],
finger<i>.qd[k] (the FMU's input names), each [controller.torque<i>, <finger>.torque] becomes
finger<i>.u[k] -> <finger>.u[k].
"""
from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from blindgrasp.components import GraspController, System
from blindgrasp.solver import Problem, Result

from .fmu_slave import FmuSlave
from .master import ALGORITHMS, Progress
from .plant_slave import PlantSlave
from .slave import CosimError


def controller_connections(system: System, plant: str = "plant",
                           controller: str | None = None) -> list[tuple[str, str]]:
    """(from, to) pairs between the plant slave and the controller slave (FMU variable names)."""
    found = [c for c in system.components.values() if isinstance(c, GraspController)]
    if len(found) != 1:
        raise CosimError(f"system '{system.name}': expected exactly one blind-grasp controller "
                         f"(BlindGraspController or BlindGraspController3D), found {len(found)}")
    ctrl = found[0]
    cname = controller or ctrl.name
    pairs = []
    for a, b in system.connections:
        if b.component == ctrl.name and b.name.startswith("sensor"):
            i = b.name[len("sensor"):]
            for var in ("q", "qd"):
                pairs += [(f"{plant}.{a.component}.{var}[{k}]", f"{cname}.finger{i}.{var}[{k}]")
                          for k in range(1, a.size + 1)]
        elif a.component == ctrl.name and a.name.startswith("torque"):
            i = a.name[len("torque"):]
            pairs += [(f"{cname}.finger{i}.u[{k}]", f"{plant}.{b.component}.u[{k}]") for k in range(1, b.size + 1)]
    return pairs


def cosimulate(problem: Problem, h: float, fmi_version: int = 2,
                        algorithm: str = "gauss-seidel", workdir: str | Path | None = None, *,
                        stop_time: float | None = None,
                        order: Sequence[str] | None = None, observe: Sequence[str] = (),
                        progress: bool | Callable[[Progress], None] | None = None) -> Result:
    """Export the problem's controller as an FMU (FMI 2 or 3), step it with the plant slave.

    h          communication step [s]
    algorithm  "gauss-seidel" (plant, then controller, unless `order` says otherwise) or "jacobi"
    workdir    where the FMU is written (kept); default: a temporary directory, removed afterwards
    stop_time  end of the run (default: the problem's stop_time)
    observe    plant variables recorded besides the states (e.g. tip1.f)
    Returns the Result (time, plant states, controller torques finger<i>.u[k], observed variables).
    """
    from blindgrasp.fmu.controller import controller_of, export_controller

    if algorithm not in ALGORITHMS:
        raise CosimError(f"algorithm {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    sc = problem
    t_end = stop_time if stop_time is not None else sc.stop_time
    with tempfile.TemporaryDirectory(prefix="cosim_") as tmp:
        base = Path(workdir) if workdir is not None else Path(tmp)
        base.mkdir(parents=True, exist_ok=True)
        fmu = export_controller(sc, base / f"BlindGraspController_fmi{fmi_version}.fmu", fmi_version)
        plant = PlantSlave(sc, "plant", observe=observe)
        system = sc.build()
        ctrl_name = controller_of(system).name
        connections = controller_connections(system, plant.name, ctrl_name)
        controller = FmuSlave(fmu, ctrl_name, workdir=Path(tmp) / "unzipped")
        master = ALGORITHMS[algorithm]([plant, controller], connections, h,
                                       order=order or [plant.name, controller.name], progress=progress)
        result = master.run(t_end)
        result.stats["fmu"] = str(fmu) if workdir is not None else None
        return result
