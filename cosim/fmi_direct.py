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


def _entry(fmu, name: str, argtypes):
    """A fresh function object of the FMU library's `name` (fmpy's own keeps its argtypes)."""
    fn = fmu.dll[name]
    fn.argtypes, fn.restype = argtypes, ctypes.c_int
    return fn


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
        self._args = (self.component, self.vrs.ctypes.data, n, self.values.ctypes.data,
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
        else:
            self._flags = (ctypes.c_bool * 3)()
            self._last = ctypes.c_double()
            self._fn = _entry(fmu, self.name, [_vp, d, d, b, _vp, _vp, _vp, _vp])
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
    """The matrix d unknowns / d knowns: one directional derivative per known (seed e_j)."""

    def __init__(self, fmu, fmi_version: int, unknowns, knowns):
        super().__init__(fmu, f"fmi{fmi_version}GetDirectionalDerivative")
        self.unknowns = np.array(unknowns, dtype=np.uint32)
        self.knowns = np.array(knowns, dtype=np.uint32)
        nu, nk = len(self.unknowns), len(self.knowns)
        self.J = np.zeros((nk, nu))                 # row j: the column for known j (C order)
        self._seed = np.ones(1)
        if fmi_version == 2:      # (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)
            self._fn = _entry(fmu, self.name, [_vp, _vp, _size, _vp, _size, _vp, _vp])
            self._args = [(self.component, self.unknowns.ctypes.data, nu, self.knowns.ctypes.data + 4 * j, 1,
                           self._seed.ctypes.data, self.J.ctypes.data + 8 * nu * j) for j in range(nk)]
        else:                     # (..., seed, nSeed, sensitivity, nSensitivity)
            self._fn = _entry(fmu, self.name, [_vp, _vp, _size, _vp, _size, _vp, _size, _vp, _size])
            self._args = [(self.component, self.unknowns.ctypes.data, nu, self.knowns.ctypes.data + 4 * j, 1,
                           self._seed.ctypes.data, 1, self.J.ctypes.data + 8 * nu * j, nu) for j in range(nk)]

    def __call__(self) -> np.ndarray:
        """d unknowns / d knowns (unknowns x knowns); a view of the buffer."""
        fn, check = self._fn, self._check
        for args in self._args:
            check(fn(*args))
        return self.J.T
