"""blindgrasp.cosim: a co-simulation master (Jacobi, Gauss-Seidel) and its slaves.

Slaves: FmuSlave (an FMI 2.0 / 3.0 Co-Simulation FMU through fmpy), MeSlave (a Model Exchange
FMU with CVode and its events; `fmu_slave` picks one of the two), PlantSlave (a scenario's
fingers, tips and object stepped with IDAS; coulomb tips switch modes inside its steps), FunctionSlave (a CasADi law evaluated in Python), MujocoSlave (the
plant as a MuJoCo model, cosim/mujoco_plant.py; the `mujoco` package is imported when one is built).
`cosimulate` runs a problem with its controller exported as an FMU; `System` (cosim/system.py) is
a system of any FMUs (SlaveSpec: path, parameters, start values) with its connections.
"""
if __name__ != "blindgrasp.cosim":
    raise ImportError("import this package as blindgrasp.cosim (install the project: make test), "
                      "not from the source folder: a second copy of its classes would not be "
                      "the installed ones")
from .fmu_slave import FmuSlave
from .function_slave import FunctionSlave
from .me_slave import MeSlave, fmu_slave
from .master import ALGORITHMS, GaussSeidel, Jacobi, Master, Progress
from .mujoco_plant import MujocoSlave
from .plant_slave import PlantSlave, plant_system
from .closed_loop import controller_connections, cosimulate
from .slave import ContactLost, CosimError, Slave, SlaveError, Terminated
from .system import SlaveSpec, System

__all__ = ["ALGORITHMS", "ContactLost", "CosimError", "FmuSlave", "FunctionSlave", "GaussSeidel", "Jacobi",
           "Master", "MeSlave", "MujocoSlave", "PlantSlave", "Progress", "Slave", "SlaveError", "SlaveSpec", "System",
           "Terminated", "controller_connections",
           "cosimulate", "fmu_slave", "plant_system"]
