"""The FMI calls of a co-simulation step, straight through ctypes on preallocated arrays.

fmpy's wrappers build ctypes arrays from Python lists and check and log every call: 3-5 us a call,
and a Jacobian-coupled step makes 13 of them on the controller (set, doStep, get and one
directional derivative per input). These are the same standard entry points of the same loaded
library and instance (fmi2SetReal / fmi3SetFloat64, fmi2GetReal / fmi3GetFloat64, fmi2DoStep /
fmi3DoStep, fmi2GetDirectionalDerivative / fmi3GetDirectionalDerivative), called with the value
references and values in numpy arrays that live as long as the plan: ~0.5 us a call. A status
above Warning raises fmpy's FMICallException, as fmpy's own wrapper does, so the slave's error
handling is unchanged.
"""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException

_vp, _size = ctypes.c_void_p, ctypes.c_size_t


def _methods():
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    names = ("doStep", "getReal", "setReal", "getFloat64", "setFloat64", "fmi2GetDirectionalDerivative",
             "fmi3GetDirectionalDerivative")
    return {cls: {n: getattr(cls, n, None) for n in names} for cls in (FMU2Slave, FMU2Model, FMU3Slave, FMU3Model)}


_FMPY = _methods()          # fmpy's own methods, as imported (before anybody wraps them)


def allowed(fmu) -> bool:
    """Whether direct calls do what fmpy's wrappers would: an fmpy FMU class whose methods are its
    own (no tracer wrapped them) and no FMI call logger set. Otherwise every call goes through fmpy,
    so that whoever watches it sees every call."""
    own = _FMPY.get(type(fmu))
    return (own is not None and getattr(fmu, "fmiCallLogger", None) is None
            and all(getattr(type(fmu), n, None) is f for n, f in own.items()))


def _entry(fmu, name: str, argtypes):
    """A fresh function object of the FMU library's `name` (fmpy's own keeps its argtypes), called
    with arguments built once as these ctypes types (`_args`): nothing is converted per call."""
    fn = fmu.dll[name]
    fn.argtypes, fn.restype = None, ctypes.c_int
    fn.types = argtypes
    return fn


def _address(component) -> int:
    """fmpy keeps the instance as an int (a c_void_p result) or a c_void_p."""
    return getattr(component, "value", component)


def _args(fn, *values):
    """The arguments of fn as ctypes objects of its declared types."""
    return tuple(t(v) for t, v in zip(fn.types, values))


class _Call:
    def __init__(self, fmu, name):
        self.name, self.component = name, fmu.component

    def _check(self, status: int):
        if status > 1:                      # fmi2OK / fmi3OK 0, Warning 1
            raise FMICallException(function=self.name, status=status)


class Values(_Call):
    """Get or set the Float64 (FMI 2 Real) variables `vrs`, in one call; `values` is the buffer."""

    def __init__(self, fmu, fmi_version: int, vrs, setter: bool):
        kind = ("Set" if setter else "Get") + ("Real" if fmi_version == 2 else "Float64")
        super().__init__(fmu, f"fmi{fmi_version}{kind}")
        self.vrs = np.array(vrs, dtype=np.uint32)
        self.values = np.zeros(len(self.vrs))
        extra = [] if fmi_version == 2 else [_size]          # FMI 3: nValues
        self._fn = _entry(fmu, self.name, [_vp, _vp, _size, _vp, *extra])
        n = len(self.vrs)
        self._args = _args(self._fn, _address(self.component), self.vrs.ctypes.data, n, self.values.ctypes.data,
                           *([n] if fmi_version == 3 else []))

    def __call__(self) -> np.ndarray:
        self._check(self._fn(*self._args))
        return self.values


class DoStep(_Call):
    """fmi2DoStep / fmi3DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true); FMI 3's outputs
    (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime) as fmpy returns them."""

    def __init__(self, fmu, fmi_version: int):
        super().__init__(fmu, f"fmi{fmi_version}DoStep")
        self.v = fmi_version
        d, b = ctypes.c_double, ctypes.c_int if fmi_version == 2 else ctypes.c_bool
        if fmi_version == 2:
            self._fn = _entry(fmu, self.name, [_vp, d, d, ctypes.c_int])
            self._fn.argtypes = self._fn.types
        else:
            self._flags = (ctypes.c_bool * 3)()
            self._last = ctypes.c_double()
            self._fn = _entry(fmu, self.name, [_vp, d, d, b, _vp, _vp, _vp, _vp])
            self._fn.argtypes = self._fn.types
            base = ctypes.addressof(self._flags)
            self._out = (base, base + 1, base + 2, ctypes.addressof(self._last))

    def __call__(self, t: float, h: float):
        if self.v == 2:
            self._check(self._fn(self.component, t, h, 1))
            return None
        self._check(self._fn(self.component, t, h, True, *self._out))
        f = self._flags
        return f[0], f[1], f[2], self._last.value


class Jacobian(_Call):
    """The matrix d unknowns / d knowns by directional derivatives, columns compressed.

    rows[j]: the unknowns (positions) that may depend on known j (the FMU's ModelStructure); None:
    all. Knowns whose row sets are disjoint share one call with the sum of their unit seeds
    (Curtis, Powell & Reid 1974; greedy grouping): for the blind-grasp law the five joint rates
    each drive one torque only, so 6 calls give the 5 x 10 matrix instead of 10."""

    def __init__(self, fmu, fmi_version: int, unknowns, knowns, rows=None):
        super().__init__(fmu, f"fmi{fmi_version}GetDirectionalDerivative")
        self.unknowns = np.array(unknowns, dtype=np.uint32)
        nu, nk = len(self.unknowns), len(knowns)
        rows = [set(range(nu)) if rows is None or rows[j] is None else set(rows[j]) for j in range(nk)]
        self.groups: list[list[int]] = []
        used: list[set] = []
        for j in range(nk):
            g = next((g for g, u in enumerate(used) if not u & rows[j]), None)
            if g is None:
                self.groups.append([j])
                used.append(set(rows[j]))
            else:
                self.groups[g].append(j)
                used[g] |= rows[j]
        # J[i, j] = sens[g, i] for each j of group g and i of rows[j]: one gather, one scatter (flat)
        pairs = [(g, i, j) for g, grp in enumerate(self.groups) for j in grp for i in sorted(rows[j])]
        self._to = np.array([i * nk + j for _, i, j in pairs], dtype=np.intp)
        self._from = np.array([g * nu + i for g, i, _ in pairs], dtype=np.intp)
        self._knowns = [np.array([knowns[j] for j in grp], dtype=np.uint32) for grp in self.groups]
        self._seeds = [np.ones(len(grp)) for grp in self.groups]
        self._sens = np.zeros((len(self.groups), nu))
        self.J = np.zeros((nu, nk))
        if fmi_version == 2:      # (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)
            self._fn = _entry(fmu, self.name, [_vp, _vp, _size, _vp, _size, _vp, _vp])
            self._args = [_args(self._fn, _address(self.component), self.unknowns.ctypes.data, nu, k.ctypes.data, len(k),
                                sd.ctypes.data, self._sens[g].ctypes.data)
                          for g, (k, sd) in enumerate(zip(self._knowns, self._seeds))]
        else:                     # (..., seed, nSeed, sensitivity, nSensitivity)
            self._fn = _entry(fmu, self.name, [_vp, _vp, _size, _vp, _size, _vp, _size, _vp, _size])
            self._args = [_args(self._fn, _address(self.component), self.unknowns.ctypes.data, nu, k.ctypes.data, len(k),
                                sd.ctypes.data, len(k), self._sens[g].ctypes.data, nu)
                          for g, (k, sd) in enumerate(zip(self._knowns, self._seeds))]

    def __call__(self) -> np.ndarray:
        """d unknowns / d knowns (unknowns x knowns); the buffer, overwritten by the next call."""
        fn, check = self._fn, self._check
        for args in self._args:
            check(fn(*args))
        self.J.ravel()[self._to] = self._sens.ravel()[self._from]
        return self.J
