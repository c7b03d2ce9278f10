"""`blindgrasp export-ssp SCENARIO -o grasp.ssp`: the grasp as an SSP 1.0 archive (cosim/ssp.py).

What the archive holds:
  resources/plant.fmu        the plant (fingers, tips, object) as a Co-Simulation FMU with its own
                             integrator (fmu/plant_export.py, docs/plant-fmu.md; inner step --inner-step)
  resources/<ctrl>.fmu       the controller FMU (cosim_report.controller_fmu: the one `blindgrasp cosim`
                             runs), named as the scenario's controller component
  resources/<name>.ssv       each FMU's parameters with the scenario's values (the plant's geometry,
                             tips and object; the controller's gains and knowledge)
  SystemStructure.ssd        the two components with their connectors (units from the FMUs), the
                             scenario's own plant <-> controller connections (cosim.controller_connections),
                             the parameter bindings, and ssd:DefaultExperiment: start 0, the scenario's
                             stop time; the communication step (the scenario's cosimulation.step, or
                             --step), algorithm and order in the org.blindgrasp.cosimulation annotation
                             (cosim/ssp.py; OMSimulator's FixedStepMaster annotation too).
The SSP holds FMUs only, so its plant is the CS plant FMU, not the IDAS plant slave `blindgrasp cosim`
uses by default: the two agree to the plant FMU's integration error (SDIRK2, second order in the
inner step), not to roundoff. Run in our master at the same step, the SSP equals the scenario
co-simulated with the same plant FMU ({fmu: path} slave) to roundoff (tests/test_ssp.py). The
coupling (zoh or jacobian) is not part of an SSP: an importer holds inputs over the step (zoh).
"""
from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

from .cosim_report import controller_fmu
from .errors import ScenarioWarning
from .scenario import Scenario, ScenarioError

PLANT = "plant"


def grasp_system(scenario: Scenario, workdir: str | os.PathLike, fmi_version: int = 2,
                 inner_step: float | None = None) -> dict:
    """The grasp as SSP parts: {"slaves": {name: FMU path}, "connections", "parameters",
    "default_experiment", "algorithm", "order"} (the keyword arguments of cosim.ssp.write_ssp)."""
    from blindgrasp.cosim import controller_connections
    from blindgrasp.cosim.ssp import parameter_values
    from blindgrasp.fmu.controller import controller_of
    from blindgrasp.fmu.plant_export import DEFAULT_INNER_STEP, export_plant

    problem = scenario.problem()
    system = problem.build()
    ctrl = controller_of(system).name
    plant = export_plant(problem, Path(workdir) / f"{PLANT}.fmu", fmi_version, "cs",
                         inner_step=DEFAULT_INNER_STEP if inner_step is None else inner_step)
    slaves = {PLANT: plant, ctrl: controller_fmu(problem, fmi_version)}
    sec = scenario.model.cosimulation
    if sec.coupling == "jacobian":
        warnings.warn(f"{scenario.where('cosimulation', 'coupling')}: the SSP holds no coupling; an importer "
                      "holds the torques over the step (zoh)", ScenarioWarning, stacklevel=2)
    order = list(sec.order) if sec.order and sorted(sec.order) == sorted(slaves) else [PLANT, ctrl]
    return {"slaves": slaves,
            "connections": controller_connections(system, PLANT, ctrl),
            "parameters": {n: parameter_values(p) for n, p in slaves.items()},
            "default_experiment": {"start_time": 0.0, "stop_time": problem.stop_time, "step": sec.step},
            "algorithm": sec.algorithm, "order": order}


def export_ssp(scenario: Scenario | str | os.PathLike, output: str | os.PathLike, fmi_version: int = 2, *,
               overrides: list[str] = (), step: float | None = None, inner_step: float | None = None) -> Path:
    """Write the scenario's grasp as the SSP archive `output` (see the module docstring); returns the path.
    step: the communication step written (default: the scenario's cosimulation.step)."""
    from blindgrasp.cosim.ssp import write_ssp

    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario, list(overrides))
    if step is not None and not step > 0:
        raise ScenarioError(f"--step {step!r}: expected a communication step > 0 [s]")
    with tempfile.TemporaryDirectory(prefix="blindgrasp_ssp_") as tmp:
        parts = grasp_system(scenario, tmp, fmi_version, inner_step)
        if step is not None:
            parts["default_experiment"]["step"] = float(step)
        return write_ssp(output, name=scenario.model.name,
                         description=scenario.model.description or None, **parts)
