"""A system of FMUs: which FMUs, their parameters and start values, how they are connected, and how
the master steps them; plain data, from which the master is built (`System.master`).

    System([SlaveSpec("source", "source.fmu"), SlaveSpec("gain", "gain.fmu", parameters={"k": 2.0})],
           [("source.y", "gain.u")], step=1e-3, stop_time=10.0).run()

The face reads it from a system file's `cosimulation:` section (blindgrasp/system_file.py) and an
SSP's SSD gives the same fields. Defaults follow the master's: step, start and stop time from the
FMUs' DefaultExperiment where not given (cosim/master.py). Recorded columns are always named
"slave.variable" (a whole FMI 3 array recorded by its name gives one column per element), so that
two FMUs with outputs of the same name stay apart; by default every output of every slave is
recorded, in stepping order. Only the zero-order hold couples such a system: the Jacobian coupling
needs the grasp's plant (cosim/coupling.py).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from blindgrasp.solver.result import Result

from .master import ALGORITHMS, Master, Progress
from .me_slave import fmu_slave
from .slave import CosimError, Slave

COUPLINGS = ("zoh",)


@dataclass(frozen=True)
class SlaveSpec:
    """One FMU of a system.

    name        the slave's name (no '.')
    fmu         path of the .fmu file
    interface   "cs" | "me" | None (Co-Simulation if the FMU has it, else Model Exchange)
    parameters  parameter name -> start value (a whole array as a list)
    start       name -> start value of any variable settable before initialisation (inputs,
                parameters, states: FmuSlave's `start`)
    """

    name: str
    fmu: Path
    interface: str | None = None
    parameters: Mapping[str, object] = field(default_factory=dict)
    start: Mapping[str, object] = field(default_factory=dict)

    def slave(self) -> Slave:
        """The FMU as a slave (FmuSlave or MeSlave); CosimError if the FMU or a name is wrong."""
        return fmu_slave(Path(self.fmu), self.name, self.interface, parameters=dict(self.parameters),
                         start=dict(self.start))


class _Structure(Master):
    """The master's checks of a system's connections and records, a loop kept rather than refused
    (never run): what `System.algebraic_loop` asks."""

    def _refuse_algebraic_loops(self):
        pass


@dataclass
class System:
    """FMUs, their connections and the master's settings (defaults as the master's: see above).

    slaves       the FMUs, in the default stepping order
    connections  (from "slave.output", to "slave.input") pairs
    step         communication step h [s] (None: the FMUs' DefaultExperiment stepSize)
    start_time   [s] (None: DefaultExperiment startTime, else 0)
    stop_time    [s] (None: DefaultExperiment stopTime)
    algorithm    "gauss-seidel" | "jacobi"
    coupling     "zoh" (inputs held over each communication step)
    order        slave names in stepping order (None: as listed)
    record       "slave.variable" outputs to record (None: every output of every slave)
    """

    slaves: Sequence[SlaveSpec]
    connections: Sequence[tuple[str, str]] = ()
    step: float | None = None
    start_time: float | None = None
    stop_time: float | None = None
    algorithm: str = "gauss-seidel"
    coupling: str = "zoh"
    order: Sequence[str] | None = None
    record: Sequence[str] | None = None

    def __post_init__(self):
        if self.algorithm not in ALGORITHMS:
            raise CosimError(f"algorithm {self.algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
        if self.coupling not in COUPLINGS:
            raise CosimError(f"coupling {self.coupling!r}: a system of FMUs is coupled by zero-order hold "
                             "(zoh); the Jacobian coupling needs the grasp's plant (a scenario with components:)")
        names = [s.name for s in self.slaves]
        if not names:
            raise CosimError("a system needs at least one slave")
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise CosimError(f"two slaves are named '{twice[0]}'")

    def build_slaves(self) -> dict[str, Slave]:
        """name -> the slave of each FMU (CosimError naming the slave if one is wrong)."""
        out = {}
        for spec in self.slaves:
            try:
                out[spec.name] = spec.slave()
            except CosimError as err:
                raise CosimError(f"slave '{spec.name}': {err}") from None
        return out

    def columns(self, slaves: Mapping[str, Slave]) -> dict[str, str]:
        """Recorded column -> "slave.output": `record` (whole arrays element-wise) or every output."""
        order = list(self.order) if self.order is not None else [s.name for s in self.slaves]
        if self.record is None:
            return {f"{s}.{v}": f"{s}.{v}" for s in order if s in slaves for v in slaves[s].outputs}
        out = {}
        for path in self.record:
            s, dot, v = str(path).partition(".")
            if not dot or not v:
                raise CosimError(f"record '{path}': expected 'slave.variable'")
            if s not in slaves:
                raise CosimError(f"record '{path}': no slave '{s}'; slaves are: {', '.join(slaves)}")
            for e in slaves[s].expand(v):
                out[f"{s}.{e}"] = f"{s}.{e}"
        return out

    def master(self, progress: bool | Callable[[Progress], None] | None = None,
               slaves: Mapping[str, Slave] | None = None) -> Master:
        """The master (GaussSeidel or Jacobi) over the slaves (built now unless given)."""
        slaves = self.build_slaves() if slaves is None else slaves
        return ALGORITHMS[self.algorithm](slaves, list(self.connections), self.step, self.start_time,
                                          order=self.order, record=self.columns(slaves), progress=progress)

    def algebraic_loop(self, slaves: Mapping[str, Slave] | None = None) -> list[str] | None:
        """The algebraic loop the connections close (Master.algebraic_loop), or None; the
        connections and records are checked as the master checks them (CosimError)."""
        slaves = self.build_slaves() if slaves is None else slaves
        return _Structure(slaves, list(self.connections), 1.0, 0.0, order=self.order,
                          record=self.columns(slaves)).algebraic_loop()

    def resolved(self, master: Master) -> "System":
        """This system with the defaults the master took filled in: step, start and stop time, order
        and the recorded outputs."""
        stop = self.stop_time if self.stop_time is not None else master._proposed(1, "stop time")
        return System(list(self.slaves), [tuple(c) for c in self.connections], master.h, master.t0, stop,
                      self.algorithm, self.coupling, list(master.order), list(master.columns))

    def run(self, progress: bool | Callable[[Progress], None] | None = None) -> Result:
        """Build the master and co-simulate from start_time to stop_time."""
        return self.master(progress).run(self.stop_time)
