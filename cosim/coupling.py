"""Jacobian ("linear-implicit") coupling of the plant slave with a static controller (issue 7, 4b).

A zero-order hold makes the controller's damping -c q' explicit over the step: unstable once
c h / I_eff > 2 (cosim/stability.py). Instead the plant integrates over [t_k, t_k + h] with the
controller linearised at the communication point,

    u(t) = u_k + du/dy (y(t) - y_ref),

y = the joint angles and velocities the controller reads (plant states), du/dy from the
controller's directional derivatives (FMI 2 fmi2GetDirectionalDerivative / FMI 3
fmi3GetDirectionalDerivative; the exported controller FMU computes them from the CasADi Jacobian of
its law) and y_ref the plant outputs u_k was computed from: y(t_k) with Gauss-Seidel, y(t_{k-1})
with Jacobi (the controller's answer is one step late; the affine input also undoes that delay to
first order). The stiff damping term is then inside the plant's implicit integration.

Use: `JacobianCoupling(plant, controller, connections, algorithm)` before the master's run; it
attaches itself to the plant slave, which asks it for du/dx at the start of every step.
"""
from __future__ import annotations

import time as _time
from collections.abc import Sequence

import casadi as ca
import numpy as np

from fmpy.fmi1 import FMICallException

from .fastcall import FastCall
from .fmi_direct import Jacobian, allowed
from .fmu_slave import FmuSlave
from .function_slave import FunctionSlave
from .slave import CosimError, Slave, SlaveError


def _provides_derivatives(slave: FmuSlave, flag: str) -> bool:
    """The CoSimulation capability flag. fmpy reads FMI 3's plural attribute under FMI 2's singular
    name (and so misses it): for FMI 3 the XML itself is read."""
    if slave.fmi_version == 2:
        caps = slave.model_description.coSimulation
        return bool(caps is not None and caps.providesDirectionalDerivative)
    import xml.etree.ElementTree as ET
    import zipfile

    try:
        with zipfile.ZipFile(slave.path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError):
        return False
    cs = root.find("CoSimulation")
    return cs is not None and cs.get(flag) == "true"


class _FmuJacobian:
    """du/dy of an FmuSlave at its current inputs: one directional derivative per input (seed e_j),
    through direct calls on preallocated arrays (cosim/fmi_direct.py)."""

    def __init__(self, slave: FmuSlave, outputs: Sequence[str], inputs: Sequence[str]):
        md = slave.model_description
        flag = "providesDirectionalDerivative" if slave.fmi_version == 2 else "providesDirectionalDerivatives"
        if not _provides_derivatives(slave, flag):
            raise CosimError(f"slave '{slave.name}': the FMU does not provide directional derivatives "
                             f"({flag}=\"false\" in its modelDescription.xml): the Jacobian coupling needs them; "
                             "use the zero-order hold (--coupling zoh)")
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = slave
        self._unknowns, self._knowns = [vr[n] for n in outputs], [vr[n] for n in inputs]
        # which outputs may depend on each input: the ModelStructure (FMI 2.0 2.2.8, FMI 3.0 2.4.8)
        deps = slave.feedthrough()
        self._rows = [[i for i, o in enumerate(outputs) if n in deps.get(o, inputs)] for n in inputs]
        self._call, self._instance = None, None

    def calls(self):
        """The callable giving du/dy for the slave's current instance: a fmi_direct Jacobian, or _ViaFmpy."""
        fmu = self.slave._fmu
        if fmu is None:
            raise SlaveError(f"{self.slave.name}: not set up (no FMU instance for its directional derivatives)")
        if self._instance is not fmu:          # a new instance (the slave's setup): new entry points
            self._call = (Jacobian(fmu, self.slave.fmi_version, self._unknowns, self._knowns, self._rows)
                          if allowed(fmu) else _ViaFmpy(self.slave, self._unknowns, self._knowns))
            self._instance = fmu
        return self._call

    def __call__(self) -> np.ndarray:
        call = self.calls()
        try:
            return call()
        except FMICallException as err:
            raise SlaveError(f"{self.slave.name}: fmi{self.slave.fmi_version}GetDirectionalDerivative failed: "
                             f"{err}", slave=self.slave.name) from None


class _ViaFmpy:
    """du/dy through fmpy's wrapper, one seed e_j per input (when direct calls are not allowed)."""

    def __init__(self, slave: FmuSlave, unknowns, knowns):
        if slave.fmi_version == 2:
            from fmpy.fmi2 import fmi2Real as real, fmi2ValueReference as VR
        else:
            from fmpy.fmi3 import fmi3Float64 as real, fmi3ValueReference as VR
        self.slave, self.nu = slave, len(unknowns)
        self._unknowns = (VR * self.nu)(*unknowns)
        self._knowns = [(VR * 1)(k) for k in knowns]
        self._seed, self._sens = (real * 1)(1.0), (real * self.nu)()
        self._J = np.zeros((self.nu, len(knowns)))

    def __call__(self) -> np.ndarray:
        fmu = self.slave._fmu
        for j, known in enumerate(self._knowns):
            if self.slave.fmi_version == 2:
                fmu.fmi2GetDirectionalDerivative(fmu.component, self._unknowns, self.nu, known, 1, self._seed,
                                                 self._sens)
            else:
                fmu.fmi3GetDirectionalDerivative(fmu.component, self._unknowns, self.nu, known, 1, self._seed, 1,
                                                 self._sens, self.nu)
            self._J[:, j] = np.ctypeslib.as_array(self._sens)
        return self._J


class _LawJacobian:
    """du/dy of a FunctionSlave (the CasADi law in Python) at its current inputs."""

    def __init__(self, slave: FunctionSlave, outputs: Sequence[str], inputs: Sequence[str]):
        y, p, c = (ca.SX.sym(n, slave.fn.numel_in(k)) for k, n in enumerate(("y", "p", "c")))
        self.fn = FastCall(ca.Function("du_dy", [y, p, c], [ca.densify(ca.jacobian(slave.fn(y, p, c), y))]))
        self.shape = (slave.fn.numel_out(0), slave.fn.numel_in(0))
        self.slave = slave
        self.rows = [slave.outputs.index(n) for n in outputs]
        self.cols = [slave.inputs.index(n) for n in inputs]

    def __call__(self) -> np.ndarray:
        s = self.slave
        if s._initializing:
            s.c = s.y[s._captured_from].copy()
        J = self.fn(s.y, s.p, s.c)[0].reshape(self.shape, order="F")
        return J[np.ix_(self.rows, self.cols)]


def controller_jacobian(slave: Slave, outputs: Sequence[str], inputs: Sequence[str]):
    """A callable giving du/dy (outputs x inputs, by name) of a controller slave at its current inputs."""
    if isinstance(slave, FmuSlave):
        return _FmuJacobian(slave, outputs, inputs)
    if isinstance(slave, FunctionSlave):
        return _LawJacobian(slave, outputs, inputs)
    fn = getattr(slave, "input_jacobian", None)
    if fn is None:
        raise CosimError(f"slave '{slave.name}' ({type(slave).__name__}) gives no derivatives of its outputs; "
                         "the Jacobian coupling needs an FMU with directional derivatives, a FunctionSlave, or "
                         "a slave with input_jacobian(outputs, inputs)")
    return lambda: np.asarray(fn(outputs, inputs), dtype=float)


class JacobianCoupling:
    """The plant slave integrates with u(t) = u_k + du/dy (y(t) - y_ref) (see the module docstring).

    plant        the PlantSlave (its inputs are driven by the controller, its states feed it)
    controller   the controller slave (FmuSlave with directional derivatives, or FunctionSlave)
    connections  the master's (from "slave.output", to "slave.input") pairs
    algorithm    "gauss-seidel" (y_ref = y(t_k)) or "jacobi" (y_ref = y(t_{k-1}))
    """

    def __init__(self, plant, controller: Slave, connections: Sequence[tuple[str, str]],
                 algorithm: str = "gauss-seidel", curvature: bool = True):
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise CosimError(f"algorithm {algorithm!r}: expected 'gauss-seidel' or 'jacobi'")
        if not hasattr(plant, "set_input_jacobian"):
            raise CosimError(f"slave '{plant.name}': the Jacobian coupling needs a PlantSlave")
        self.plant, self.controller, self.algorithm = plant, controller, algorithm
        x_index = {n: k for k, n in enumerate(plant.flat.x_names)}
        reads, drives = [], []           # (plant state, controller input), (controller output, plant input)
        for a, b in connections:
            sa, va = a.split(".", 1)
            sb, vb = b.split(".", 1)
            if sa == plant.name and sb == controller.name:
                if va not in x_index:
                    raise CosimError(f"connection {a} -> {b}: the Jacobian coupling needs the controller to read "
                                     f"plant states; '{va}' is not one")
                reads.append((va, vb))
            elif sa == controller.name and sb == plant.name:
                drives.append((va, vb))
        if not reads or not drives:
            raise CosimError(f"Jacobian coupling: no connections between '{plant.name}' and '{controller.name}'")
        self._jac = controller_jacobian(controller, [o for o, _ in drives], [i for _, i in reads])
        self.C = np.zeros((len(reads), len(x_index)))
        for j, (state, _) in enumerate(reads):
            self.C[j, x_index[state]] = 1.0
        self.S = np.zeros((len(plant.inputs), len(drives)))
        for i, (_, inp) in enumerate(drives):
            self.S[plant.inputs.index(inp), i] = 1.0
        # D = S J C is a scatter of J when every controller input reads its own state: D[ix] = J
        rows, cols = [plant.inputs.index(i) for _, i in drives], [x_index[s] for s, _ in reads]
        nx = len(x_index)
        self._scatter = (np.array([r * nx + c for r in rows for c in cols], dtype=np.intp)
                         if len(set(cols)) == len(cols) else None)
        self._rows_cols = (rows, cols)
        self._in_c = None               # the plant's C assembly of its parameters (decided at the first step)
        self.curvature = curvature and algorithm == "gauss-seidel"
        self.reset()
        plant.coupling = self

    def reset(self):
        """A new run (the plant's setup)."""
        self._x_prev = self._last = None
        self.time = 0.0                 # wall time of before_step in this run [s] (benchmarks)

    def before_step(self, plant):
        """du/dx for the step starting now, and the state u was evaluated at."""
        w = _time.perf_counter()
        J = self._jac()
        if self._c_assembly(plant):
            self._in_c(np.ascontiguousarray(J, dtype=float), self._last is None)
            self._last = True
            self.time += _time.perf_counter() - w
            return
        if self._scatter is not None:
            D = np.zeros((self.S.shape[0], self.C.shape[1]))
            D.ravel()[self._scatter] = J.ravel()
        else:
            D = self.S @ J @ self.C
        x, u = plant.x, plant.p[plant.input_positions]      # (the plant replaces x, never changes it)
        if self.algorithm == "gauss-seidel" or self._x_prev is None:
            x_ref = x
        else:
            x_ref = self._x_prev
        r = None
        if self.curvature and self._last is not None:
            # what the last step's affine input missed at its end, u(y_k+1) - u_k - D_k (x_k+1 - x_k):
            # the law's curvature, second order in h; extrapolated over this step as r tau^2
            x0, u0, D0 = self._last
            r = u - u0 - D0 @ (x - x0)
        self._x_prev = x
        self._last = (x, u, D)
        plant._affine(D, x_ref, np.zeros(len(u)) if r is None else r)
        self.time += _time.perf_counter() - w

    def _c_assembly(self, plant):
        """The plant's C assembly of D, x_ref, r (Gauss-Seidel with the C step; decided once), or False."""
        if self._in_c is None:
            make = getattr(plant, "_c_coupled", None)
            ok = make is not None and self.algorithm == "gauss-seidel" and self._scatter is not None
            self._in_c = (ok and make(*self._rows_cols, self.curvature)) or False
        return self._in_c

    def detach(self):
        """Back to the zero-order hold."""
        if getattr(self.plant, "coupling", None) is self:
            self.plant.coupling = None
            self.plant.set_input_jacobian(None)
