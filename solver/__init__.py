"""blindgrasp.solver: consistent initialisation, IDAS runs, the compile cache, Result.

The layer between the component library and everything that runs it (FMU export, co-simulation,
the face). It knows Problems (solver/problem.py), never scenario files.
"""
if __name__ != "blindgrasp.solver":
    raise ImportError("import this package as blindgrasp.solver (install the project: make test), "
                      "not from the source folder")

from .initialize import InitialSpec, algebraic_state, consistent_state
from .prepared import Prepared, prepare
from .problem import Problem
from .result import Result
from .simulate import Simulator, SolverOptions

__all__ = ["InitialSpec", "Prepared", "Problem", "Result", "Simulator", "SolverOptions", "algebraic_state",
           "consistent_state", "prepare"]
