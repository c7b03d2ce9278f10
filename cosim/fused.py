"""Gauss-Seidel's communication loop in C for the Jacobian-coupled plant and a controller FMU.

The Python master makes ~100 us of Python per step of this loop (paper_2d at 4 ms: the master,
the slaves' set/get/do_step, the coupling) around ~50 us of C. templates/fused_loop.c makes the
same calls in the same order on the same buffers (the plant's LIMEX step and coupled parameters,
cosim/limex_c.py; the FMU's own entry points with the arrays of cosim/fmi_direct.py's objects)
for up to CHUNK steps per ctypes call; the samples are written into the master's table after each
chunk, so the results are the Python path's bit for bit (tests/test_fused.py).

Used by GaussSeidel.run when the run is exactly that: a PlantSlave (LIMEX in C, no contact modes)
stepped first, with a JacobianCoupling assembled in C, then an FmuSlave with direct calls allowed
(cosim/fmi_direct.allowed: no tracer, no call logger), Float64 variables, recorded plant columns
that are states. Anything else runs step by step in Python, as before.

Anything the Python path treats specially ends the chunk at that step with the step's start state
restored (see the C); Python then makes that step itself, through the master's own code, with the
calls the C made replayed (their statuses; their results are already in the buffers, and the FMU's
messages logged during the last one re-appear when it is replayed): the same error, message, time
and slave state as the Python path, without calling the FMU twice.
"""
from __future__ import annotations

import ctypes
import functools
from contextlib import contextmanager
from importlib import resources

import numpy as np

from blindgrasp.solver import cache

from .coupling import JacobianCoupling, _FmuJacobian
from .fmi_direct import DoStep, Jacobian, Values, _address
from .fmu_slave import FmuSlave
from .plant_slave import PlantSlave

CHUNK = 256        # steps per C call: ~10-20 ms of paper_2d, so progress reports stay timely

_FIELDS = """instance:p fmi:i dd:p set:p get:p dostep:p ngroups:i nunknowns:i nscatter:i unknowns:p knowns:p
nknowns:p seeds:p sens:p scatter_to:p scatter_from:p J:p nset:i nget:i nrec:i set_vr:p get_vr:p rec_vr:p set_val:p
get_val:p rec_val:p set_from:p nroute:i route_from:p route_to:p flags:p last:p logged:p limex:p coupled:p nx:i nz:i
np:i nm:i order:i every:i h_max:d P:p p:p x0:p xf:p zf:p mon:p work:p iw:p ne:i nu:i curvature:i pd:p row:p col:p
upos:p mem:p mem_saved:p u_saved:p check_monitors:i first:i jac_age:i jac_valid:i jac_n:i jac_h:d t_plant:d
t_deriv:d t_ctrl:d stage:i status:i group:i log_mark:i store_x:p store_z:p store_get:p store_rec:p store_changed:p"""
_TYPES = {"p": ctypes.c_void_p, "i": ctypes.c_longlong, "d": ctypes.c_double}
DERIV, JACNAN, LIMEX, MONITOR, SET, DOSTEP, GET, RECGET = range(1, 9)     # the C's stages


class _Struct(ctypes.Structure):
    _fields_ = [(n, _TYPES[t]) for n, t in (f.split(":") for f in _FIELDS.split())]


@functools.lru_cache(maxsize=1)
def _library():
    """bg_fused_steps of the compiled template (compile cache), or None without a compiler."""
    try:
        lib = ctypes.CDLL(str(cache.library((resources.files(__package__) / "templates" / "fused_loop.c").read_text())))
    except (RuntimeError, OSError):
        return None
    if lib.bg_fused_size() != ctypes.sizeof(_Struct):
        raise RuntimeError("cosim/templates/fused_loop.c: struct bg_fused and fused.py's _FIELDS differ")
    fn = lib.bg_fused_steps
    fn.restype, fn.argtypes = ctypes.c_longlong, [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong,
                                                  ctypes.c_longlong]
    return lib, fn


def _pointer(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value


class _Replay:
    """Stands in for a C function the fused loop called: its results first, then the real one."""

    def __init__(self, real, results, then=None):
        self.real, self.results, self.then = real, list(results), then

    def __call__(self, *args):
        if not self.results:
            return self.real(*args)
        status = self.results.pop(0)
        if not self.results and self.then is not None:
            self.then()
        return status


class FusedLoop:
    """The C loop of one run of `master` (see the module docstring); `of` decides whether it applies."""

    @classmethod
    def of(cls, master, points) -> FusedLoop | None:
        parts = _parts(master)
        return None if parts is None or _library() is None else cls(master, points, *parts)

    def __init__(self, master, points, plant, ctrl, coupling, jac, coupled, plans):
        self.master, self.plant, self.ctrl, self.coupling = master, plant, ctrl, coupling
        self.points = np.ascontiguousarray(points, dtype=float)
        self.jac, self.coupled, self.c = jac, coupled, plant._c_limex
        set_plan, get_plan, rec_plan, self.stepper = plans
        self.calls = {"jac": jac, "set": set_plan, "get": get_plan, "rec": rec_plan, "dostep": self.stepper}
        s = self.s = _Struct()
        keep = self._keep = []

        def ptr(a, dtype=None):
            a = np.ascontiguousarray(a, dtype=dtype)
            keep.append(a)
            return a.ctypes.data

        fmu, c = ctrl._fmu, self.c
        s.instance, s.fmi = _address(fmu.component), ctrl.fmi_version
        s.dd, s.set, s.get, s.dostep = (_pointer(o._fn) for o in (jac, set_plan, get_plan, self.stepper))
        s.ngroups, s.nunknowns, s.nscatter = len(jac._knowns), len(jac.unknowns), len(jac._to)
        s.unknowns, s.sens, s.J = jac.unknowns.ctypes.data, jac._sens.ctypes.data, jac.J.ctypes.data
        s.knowns = ptr([k.ctypes.data for k in jac._knowns], np.uint64)
        s.seeds = ptr([sd.ctypes.data for sd in jac._seeds], np.uint64)
        s.nknowns = ptr([len(k) for k in jac._knowns], np.int64)
        s.scatter_to, s.scatter_from = ptr(jac._to, np.int64), ptr(jac._from, np.int64)
        for name, plan in (("set", set_plan), ("get", get_plan), ("rec", rec_plan)):
            if plan is not None:
                setattr(s, f"n{name}", len(plan.vrs))
                setattr(s, f"{name}_vr", plan.vrs.ctypes.data)
                setattr(s, f"{name}_val", plan.values.ctypes.data)
        route = master._routes[plant.name]
        names, [(_, _, pos)] = route
        x_of = plant._plans.get(tuple(names)) or plant._plan(tuple(names))
        s.set_from = ptr(x_of[1][np.arange(len(names))[pos]], np.int64)
        cnames, [(_, inputs, cpos)] = master._routes[ctrl.name]
        got = list(cnames) if ctrl.outputs_after_set else list(master._needed[ctrl.name])
        s.nroute = len(inputs)
        s.route_from = ptr([got.index(cnames[j]) for j in np.arange(len(cnames))[cpos]], np.int64)
        s.route_to = ptr([plant._input_index[n] for n in inputs], np.int64)
        if ctrl.fmi_version == 3:
            s.flags, s.last = ctypes.addressof(self.stepper._flags), ctypes.addressof(self.stepper._last)
        s.logged = ctrl._logged.ctypes.data
        lib = c._lib
        s.limex, s.coupled = _pointer(lib.bg_limex_step), _pointer(lib.bg_coupled_parameters)
        s.nx, s.nz, s.np, s.nm, s.order = c.nx, c.nz, len(plant.p), c.nm, c.order
        s.every, s.h_max = plant.limex_jacobian_every, plant.limex_step
        for f in ("P", "x0", "xf", "zf"):
            setattr(s, f, getattr(c, f).ctypes.data)
        s.mon, s.work, s.iw = c.extra.ctypes.data, c._work.ctypes.data, c._iw.ctypes.data
        pd, row, col, upos, mem = coupled.assemble.arrays
        s.ne, s.nu, s.curvature = coupled.assemble.sizes
        s.pd, s.row, s.col, s.upos, s.mem = (a.ctypes.data for a in (pd, row, col, upos, mem))
        s.mem_saved, s.u_saved = ptr(np.zeros(mem.size)), ptr(np.zeros(len(inputs)))
        # stored per step: the plant's x and z, the controller's outputs read (and the recorded ones)
        self.store = {"x": np.zeros((CHUNK, c.nx)), "z": np.zeros((CHUNK, max(c.nz, 1))),
                      "get": np.zeros((CHUNK, s.nget)), "rec": np.zeros((CHUNK, max(s.nrec, 1))),
                      "changed": np.zeros(CHUNK, dtype=np.int64)}
        for k, a in self.store.items():
            setattr(s, f"store_{k}", a.ctypes.data)
        self._record = self._plan_record(got, rec_plan)
        self._armed: list | None = None

    def _plan_record(self, got, rec_plan):
        """[(table positions, store, store columns)] of the recorded columns."""
        m, plan = self.master, []
        for sname, (names, idx) in m._record.items():
            if sname == self.plant.name:
                plan.append((idx, "x", self.plant._plans.get(tuple(names)) or self.plant._plan(tuple(names))))
            elif rec_plan is not None:
                plan.append((idx, "rec", ("x", np.arange(len(names)))))
            else:
                plan.append((idx, "get", ("x", np.array([got.index(n) for n in names], dtype=np.intp))))
        return plan

    # -- a chunk --------------------------------------------------------------------------------
    def advance(self, k: int, n: int) -> int:
        """Steps k, k + 1, ... (at most CHUNK, up to n) in C; how many completed. A stop before that
        arms the replays for the next step, which the master then makes in Python (0 while armed)."""
        if self._armed is not None:
            return 0
        s, plant, c, coupling = self.s, self.plant, self.c, self.coupling
        c.x0[:] = plant.x
        s.p = plant.p.ctypes.data
        s.first = int(coupling._last is None)
        if s.first:
            self.coupled.views[0][:] = 0.0          # D's entries outside the coupling's (the Python path's)
        s.jac_age = plant._jac_age
        s.jac_valid = int(c._jac_of is not None)
        s.jac_h, s.jac_n = c._jac_of or (0.0, 0)
        s.check_monitors = int(plant.on_contact_loss == "stop" or not plant.contact_note)
        s.t_plant = s.t_deriv = s.t_ctrl = 0.0
        k1 = min(n, k + CHUNK)
        m = int(_library()[1](ctypes.byref(s), self.points.ctypes.data, k, k1))
        if m:
            self._commit(k, m)
        if s.stage:
            self._arm()
        return m

    def _commit(self, k: int, m: int):
        """The Python objects' state after steps k .. k + m - 1, as the Python path leaves it."""
        s, st, plant, ctrl, master = self.s, self.store, self.plant, self.ctrl, self.master
        rows = slice(k + 1, k + 1 + m)
        for idx, where, (_, cols) in self._record:
            master._data[rows, idx] = st[where][:m, cols]
        t = float(self.points[k + m])
        plant.x, plant.z, plant.t = st["x"][m - 1].copy(), st["z"][m - 1, : s.nz].copy(), t
        plant._z_current, plant._P_ready, plant._jac_age = not st["changed"][m - 1], False, int(s.jac_age)
        plant.D, plant.x_ref, plant.r = self.coupled.views
        self.c._jac_of = (float(s.jac_h), int(s.jac_n)) if s.jac_valid else None
        self.coupling._last = True
        self.coupling.time += s.t_deriv
        ctrl.t, ctrl._set_since_step = t, False
        if not ctrl.outputs_after_set:
            needed = master._needed[ctrl.name]
            master._cache[ctrl.name] = dict(zip(needed, st["get"][m - 1].copy()))
        master._fresh.clear()                 # each step reads afresh before any use
        master.slave_time[plant.name] += s.t_plant
        master.slave_time[ctrl.name] += s.t_ctrl
        master.slave_steps[plant.name] += m
        master.slave_steps[ctrl.name] += m

    # -- replays --------------------------------------------------------------------------------
    def _arm(self):
        """Replays of the calls the C made in the step it stopped at (stage, status)."""
        s, stage, status = self.s, self.s.stage, int(self.s.status)
        ng = len(self.jac._knowns)
        seq = [("jac", [0] * s.group + [status] if stage == DERIV else [0] * ng)]
        seq += [(name, [status if stage == at else 0]) for name, at in
                (("limex", LIMEX), ("set", SET), ("dostep", DOSTEP), ("get", GET), ("rec", RECGET)) if stage >= at]
        # the FMU's messages logged during the last call made here re-appear when it is replayed
        msgs, tail = self.ctrl.messages, int(self.ctrl._logged[0] - s.log_mark)
        saved = msgs[len(msgs) - tail:] if tail > 0 else []
        if saved:
            del msgs[len(msgs) - tail:]
        last_fmu = [n for n, _ in seq if n != "limex"][-1]
        self._armed = []
        for name, results in seq:
            obj, attr = (self.c, "_step") if name == "limex" else (self.calls[name], "_fn")
            then = (lambda: msgs.extend(saved)) if name == last_fmu and saved else None
            self._armed.append((obj, attr, getattr(obj, attr)))
            setattr(obj, attr, _Replay(getattr(obj, attr), results, then))

    @contextmanager
    def replaying(self):
        """The master's Python step, with the armed replays (if any) in place; removed after it."""
        try:
            yield
        finally:
            for obj, attr, real in self._armed or ():
                setattr(obj, attr, real)
            self._armed = None


def _parts(master):
    """(plant, controller, coupling, Jacobian, coupled, plans) when the run is the fused loop's
    configuration (the module docstring), else None."""
    order = [master.slaves[n] for n in master.order]
    if len(order) != 2 or type(order[0]) is not PlantSlave or type(order[1]) is not FmuSlave:
        return None
    plant, ctrl = order
    if any(a in vars(s) for s in order for a in ("do_step", "set", "get")):
        return None                            # an instance's methods replaced (a test's probe)
    coupling = plant.coupling
    if (plant.method != "limex" or not plant.options.jit or plant.modes is not None or plant.x is None
            or type(coupling) is not JacobianCoupling or coupling.controller is not ctrl
            or type(coupling._jac) is not _FmuJacobian or ctrl._fmu is None or ctrl.terminated is not None
            or plant._compiled_limex() is None or not coupling._c_assembly(plant)):
        return None
    jac = coupling._jac.calls()
    routes = master._routes
    if (type(jac) is not Jacobian or set(routes) != {plant.name, ctrl.name}
            or [t for t, _, _ in routes[plant.name][1]] != [ctrl.name]
            or [t for t, _, _ in routes[ctrl.name][1]] != [plant.name]):
        return None
    read = [routes[plant.name][0]] + [r[0] for r in [master._record.get(plant.name)] if r is not None]
    if not all(n in plant._x_index for names in read for n in names):
        return None                            # an observed variable (of z): the Python path computes it
    if not (plant.p.dtype == np.float64 and plant.p.flags.c_contiguous):
        return None
    stepper = ctrl._stepper()
    inputs = routes[plant.name][1][0][1]
    cnames = routes[ctrl.name][0]
    reads = cnames if ctrl.outputs_after_set else master._needed[ctrl.name]
    rec = master._record.get(ctrl.name)
    rec_names = rec[0] if rec is not None and ctrl.outputs_after_set and list(rec[0]) != list(cnames) else None
    plans = (_plan(ctrl._set_plans, ctrl, inputs, True), _plan(ctrl._plans, ctrl, reads, False),
             _plan(ctrl._plans, ctrl, rec_names, False) if rec_names is not None else None, stepper)
    if type(stepper) is not DoStep or None in plans[:2] or (rec_names is not None and plans[2] is None):
        return None
    return plant, ctrl, coupling, jac, coupling._in_c, plans


def _plan(store, ctrl, names, setter) -> Values | None:
    """The slave's direct Get/Set plan for names (made as its first get/set would), or None."""
    key = tuple(names)
    plan = store.get(key)
    if plan is None:
        plan = ctrl._direct_plan(key, setter)
        if plan is not None:
            store[key] = plan
    return plan if type(plan) is Values else None
