"""Export the scenario's blind-grasp controller as a Co-Simulation FMU (FMI 2.0 or 3.0).

Either controller: BlindGraspController (2-D, eqs. 18-20) or BlindGraspController3D (eqs. 52-56),
both GraspControllers. The FMU is generated from the controller's own CasADi function `law` (the
one the monolithic DAE uses); its model identifier is the controller's type name. Variables, in
value-reference order (see blindgrasp.fmu.spec for the numbering):
  inputs      finger1.q[1..n1], finger1.qd[1..n1], finger2.q[1..n2], finger2.qd[1..n2]
  outputs     finger1.u[1..n1], finger2.u[1..n2]                                  [N.m]
  parameters  every controller parameter (2-D: f_d, c[i], gamma_M, gamma_N[i], M_hat0, g, radii[i],
              finger<i>.lengths/masses/com/base; 3-D adds c_q20, gamma_N0, N_hat0[1..3]), start
              values from the scenario (knowledge bound to the plant starts at the plant's value,
              e.g. radii[1] at tip1.r)
  captured    finger<i>.q0[k]: q_i(0) of eqs. 19-20 (53-56), taken from the inputs at the end of
              initialisation (y_0i(0) follows from them through the finger kinematics)
A 3-D finger's joints are numbered as its sensor's: the base joint q_20 first.
"""
from __future__ import annotations

from pathlib import Path

from blindgrasp.components import GraspController, System
from blindgrasp.solver import Problem

from .export import export_function
from .spec import FmuExportError, FmuSpec, FmuVariable


def controller_of(system: System) -> GraspController:
    """The system's one blind-grasp controller (BlindGraspController or BlindGraspController3D)."""
    found = [c for c in system.components.values() if isinstance(c, GraspController)]
    if len(found) != 1:
        raise FmuExportError(f"system '{system.name}': expected exactly one blind-grasp controller "
                             f"(BlindGraspController or BlindGraspController3D), found {len(found)}")
    return found[0]


def controller_spec(ctrl: GraspController, experiment=(0.0, 5.0, 1e-3)) -> FmuSpec:
    """The FMU's interface for `ctrl`: inputs, outputs, parameters and captured q(0), named as above."""
    eqs = ctrl.law_equations
    inputs, outputs, captured = [], [], []
    for i, port in enumerate(ctrl.ports[f"sensor{k}"] for k in (1, 2)):
        n = port.size
        start = len(inputs)
        base = getattr(ctrl.geometries[i], "base_joint", False)      # a 3-D finger's q_20 comes first
        joint = [f"{k + 1} of finger {i + 1}" + (" (base joint, about the vertical)" if base and k == 0 else "")
                 for k in range(n)]
        inputs += [FmuVariable(f"finger{i + 1}.q[{k + 1}]", f"joint angle {joint[k]}", "rad") for k in range(n)]
        inputs += [FmuVariable(f"finger{i + 1}.qd[{k + 1}]", f"joint velocity {joint[k]}", "rad/s")
                   for k in range(n)]
        outputs += [FmuVariable(f"finger{i + 1}.u[{k + 1}]", f"joint torque {joint[k]} (eq. {eqs[1]})", "N.m")
                    for k in range(n)]
        captured += [(FmuVariable(f"finger{i + 1}.q0[{k + 1}]",
                                  f"q_{i + 1}(0)[{k + 1}]: joint angle captured at the end of initialisation "
                                  f"(eqs. {eqs[2]})", "rad"), start + k) for k in range(n)]
    prefix = f"{ctrl.name}."
    params = [FmuVariable(p.name[len(prefix):], p.description, p.unit, p.value) for p in ctrl.parameter_list()]
    return FmuSpec(model_name=ctrl.type_name,
                   description=f"Blind-grasp control law, eqs. {eqs[0]}: joint torques from joint "
                               "angles and velocities and the finger kinematics only",
                   inputs=inputs, outputs=outputs, parameters=params, captured=captured,
                   default_experiment=experiment)


def export_controller(problem: Problem, output, fmi_version: int = 2) -> Path:
    """The problem's controller -> FMU at `output`; its DefaultExperiment is the problem's horizon."""
    ctrl = controller_of(problem.build())
    spec = controller_spec(ctrl, (0.0, problem.stop_time, problem.output_interval))
    return export_function(ctrl.law, spec, output, fmi_version)
