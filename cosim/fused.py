"""Gauss-Seidel's communication loop in C for the Jacobian-coupled plant and a controller FMU.

The Python master makes ~100 us of Python per step of this loop (paper_2d at 4 ms: the master,
the slaves' set/get/do_step, the coupling) around ~50 us of C. templates/fused_loop.c makes the
same calls in the same order on the same buffers (the plant's LIMEX step and coupled parameters,
cosim/limex_c.py; the FMU's own entry points with the arrays of cosim/fmi_direct.py's objects)
for up to CHUNK steps per ctypes call; the samples are written into the master's table after each
chunk, so the results are the Python path's bit for bit (tests/test_fused.py).

Used by GaussSeidel.run when the run is exactly that: a PlantSlave (LIMEX in C, no contact modes)
stepped first, with a JacobianCoupling assembled in C, then an FmuSlave with direct calls allowed
(cosim/fmi_direct.allowed: no tracer, no call logger) reading plant states, Float64 variables.
Anything else runs step by step in Python, as before. Recorded plant outputs of z (a tip force) are
computed after each chunk from the stored steps by the plant's own compiled functions mapped over
the chunk (Function.map: the single calls' numbers); where their consistent z is not finite the
run ends at that step as the Python path's does (the controller FMU, stepped further by the C,
is terminated with the run).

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
from .fastcall import FastCall
from .fmu_slave import FmuSlave
from .limex import basic_steps
from .plant_slave import PlantSlave

CHUNK = 256        # steps per C call: ~10-20 ms of paper_2d, so progress reports stay timely

_FIELDS = """instance:p fmi:i dd:p set:p get:p dostep:p ngroups:i nunknowns:i nscatter:i unknowns:p knowns:p
nknowns:p seeds:p sens:p scatter_to:p scatter_from:p J:p nset:i nget:i nrec:i set_vr:p get_vr:p rec_vr:p set_val:p
get_val:p rec_val:p set_from:p nroute:i route_from:p route_to:p flags:p last:p logged:p limex:p coupled:p nx:i nz:i
np:i nm:i order:i every:i h_max:d P:p p:p x0:p xf:p zf:p mon:p work:p iw:p ne:i nu:i curvature:i pd:p row:p col:p
upos:p mem:p mem_saved:p u_saved:p check_monitors:i first:i jac_age:i jac_valid:i jac_n:i jac_h:d t_plant:d
t_deriv:d t_ctrl:d stage:i status:i group:i log_mark:i store_x:p store_z:p store_get:p store_rec:p store_changed:p
nP:i store_P:p ctl:p lstats:p"""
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
        self.coupled, self.c = coupled, plant._c_limex
        set_plan, get_plan, rec_plan, stepper = plans
        self.calls = {"jac": jac, "set": set_plan, "get": get_plan, "rec": rec_plan, "dostep": stepper}
        s = self.s = _Struct()
        keep = self._keep = []

        def ptr(a, dtype=None):
            a = np.ascontiguousarray(a, dtype=dtype)
            keep.append(a)
            return a.ctypes.data

        fmu, c = ctrl._fmu, self.c
        s.instance, s.fmi = _address(fmu.component), ctrl.fmi_version
        s.dd, s.set, s.get, s.dostep = (_pointer(o._fn) for o in (jac, set_plan, get_plan, stepper))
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
        x_of = _plant_plan(plant, names)
        s.set_from = ptr(x_of[1][np.arange(len(names))[pos]], np.int64)
        cnames, [(_, inputs, cpos)] = master._routes[ctrl.name]
        got = list(cnames) if ctrl.outputs_after_set else list(master._needed[ctrl.name])
        s.nroute = len(inputs)
        route_from = np.array([got.index(cnames[j]) for j in np.arange(len(cnames))[cpos]], dtype=np.intp)
        route_to = np.array([plant._input_index[n] for n in inputs], dtype=np.intp)
        s.route_from, s.route_to = ptr(route_from, np.int64), ptr(route_to, np.int64)
        if ctrl.fmi_version == 3:
            s.flags, s.last = ctypes.addressof(stepper._flags), ctypes.addressof(stepper._last)
        s.logged = ctrl._logged.ctypes.data
        lib = c._lib
        s.limex, s.coupled = _pointer(lib.bg_limex_step), _pointer(lib.bg_coupled_parameters)
        s.nx, s.nz, s.np, s.nm, s.order = c.nx, c.nz, len(plant.p), c.nm, c.order
        s.every, s.h_max = plant.limex_jacobian_every, plant.limex_step
        for f in ("P", "x0", "xf", "zf"):
            setattr(s, f, getattr(c, f).ctypes.data)
        s.mon, s.work, s.iw = c.extra.ctypes.data, c._work.ctypes.data, c._iw.ctypes.data
        s.ctl, s.lstats = c._ctl.value, c.stats.ctypes.data
        pd, row, col, upos, mem = coupled.assemble.arrays
        s.ne, s.nu, s.curvature = coupled.assemble.sizes
        s.pd, s.row, s.col, s.upos, s.mem = (a.ctypes.data for a in (pd, row, col, upos, mem))
        s.mem_saved, s.u_saved = ptr(np.zeros(mem.size)), ptr(np.zeros(len(inputs)))
        # stored per step: the plant's x and z, the controller's outputs read (and the recorded ones)
        n = self.chunk = CHUNK
        self.store = {"x": np.zeros((n, c.nx)), "z": np.zeros((n, max(c.nz, 1))), "get": np.zeros((n, s.nget)),
                      "rec": np.zeros((n, max(s.nrec, 1))), "changed": np.zeros(n, dtype=np.int64)}
        self._observed = self._plan_observed(route_from, route_to)
        if self._observed is not None:
            self.store["P"] = np.zeros((n, c.P.size))
            s.nP = c.P.size
        for k, a in self.store.items():
            setattr(s, f"store_{k}", a.ctypes.data)
        self._record = self._plan_record(got, rec_plan)
        self._armed: list | None = None
        self._fail = None                     # raises the Python path's error of an observed output

    def _plan_observed(self, route_from, route_to):
        """(table positions, the plant's outputs function, z_of and outputs over a chunk, route) when
        a recorded plant output depends on z, else None (see _observe)."""
        plant, rec = self.plant, self.master._record.get(self.plant.name)
        if rec is None or all(n in plant._x_index for n in rec[0]):
            return None
        fn = _plant_plan(plant, rec[0])
        # the same compiled functions, column by column (Function.map): the single calls' numbers
        mapped = [FastCall(f.fn.map(self.chunk)) for f in (plant._z_of, fn[1])]
        return rec[1], mapped, route_from, route_to

    def _plan_record(self, got, rec_plan):
        """[(table positions, store, store columns)] of the recorded columns."""
        m, plan = self.master, []
        for sname, (names, idx) in m._record.items():
            if sname == self.plant.name:
                if self._observed is None:
                    plan.append((idx, "x", _plant_plan(self.plant, names)))
            elif rec_plan is not None:
                plan.append((idx, "rec", ("x", np.arange(len(names)))))
            else:
                plan.append((idx, "get", ("x", np.array([got.index(n) for n in names], dtype=np.intp))))
        return plan

    # -- a chunk --------------------------------------------------------------------------------
    def advance(self, k: int) -> int:
        """Steps k, k + 1, ... (at most CHUNK, up to the run's last point) in C; how many completed. A stop before that
        arms the replays for the next step, which the master then makes in Python (0 while armed)."""
        if self._armed is not None:
            return 0
        s, plant, c, coupling = self.s, self.plant, self.c, self.coupling
        c.x0[:] = plant.x
        s.p = plant.p.ctypes.data
        s.first = int(coupling._last is None)
        if s.first:
            self.coupled.views[0][:] = 0.0          # D's entries outside the coupling's (the Python path's)
        s.jac_age = self._age0 = plant._jac_age
        s.jac_valid = int(c._jac_of is not None)
        s.jac_h, s.jac_n = c._jac_of or (0.0, 0)
        s.check_monitors = int(plant.on_contact_loss == "stop" or not plant.contact_note)
        s.t_plant = s.t_deriv = s.t_ctrl = 0.0
        k1, self._k0 = min(len(self.points) - 1, k + self.chunk), k
        m = int(_library()[1](ctypes.byref(s), self.points.ctypes.data, k, k1))
        observed, bad = self._observe(m) if self._observed is not None and m else (None, None)
        if bad is not None:                   # the Python path fails at step k + bad: done up to there
            if bad:
                self._commit(k, bad, observed)
            self._failed_at(k + bad, bad)
            return bad
        if m:
            self._commit(k, m, observed)
        if s.stage:
            self._arm()
        return m

    def _observe(self, m: int):
        """(the recorded plant outputs of steps' ends 0 .. m - 1, z there; the first row whose consistent
        z is not finite or None), as the Python path's _sample: z from 0 = g(x, z, p) with the new inputs
        (PlantSlave._consistent_z, from the step's z) when they changed, then the outputs of (x, z, p)."""
        _, (z_of, outputs), route_from, route_to = self._observed
        st, n_p, nz = self.store, len(self.plant.p), self.s.nz
        P = st["P"].copy()
        P[:m, route_to] = st["get"][:m, route_from]      # p after the controller's outputs were set
        zf = st["z"][:, :nz]
        z_new = z_of(st["x"].T, zf.T, P.T)[0].reshape((-1, self.chunk), order="F").T
        changed = st["changed"][:m].astype(bool)
        z = np.where(changed[:, None], z_new[:m], zf[:m])
        finite = np.isfinite(z).all(axis=1)
        bad = None if finite.all() else int(np.flatnonzero(~finite)[0])
        z_use = np.zeros((self.chunk, nz))
        z_use[:m] = np.where(finite[:, None], z, zf[:m])
        out = outputs(st["x"].T, z_use.T, P[:, :n_p].T)[0].reshape((-1, self.chunk), order="F").T
        return (out[:m], z[:m]), bad

    def _failed_at(self, k: int, row: int):
        """Step k (row `row` of the chunk) ends as in the Python path: both slaves stepped, then the
        plant's consistent z with the new inputs is not finite (raised by PlantSlave._consistent_z
        when the master makes that step: replaying); the controller FMU has stepped further."""
        st, plant, master, (_, _, route_from, route_to) = self.store, self.plant, self.master, self._observed
        # the step's parameters (D, x_ref, r), curvature memory and Jacobian age, where C went on
        pd, _, _, upos, mem = self.coupled.assemble.arrays
        x_start = plant.x if row == 0 else st["x"][row - 1]
        self.c.P[:] = st["P"][row]
        mem[:] = np.concatenate([x_start, self.c.P[upos], self.c.P[pd]])
        self._jacobian_after(k)
        plant.D, plant.x_ref, plant.r = self.coupled.views
        self.coupling._last = True
        plant.x, plant.z, plant.t = st["x"][row].copy(), st["z"][row, : self.s.nz].copy(), float(self.points[k + 1])
        plant.p[route_to] = st["get"][row, route_from]
        plant._z_current = False
        self.ctrl.t = plant.t
        for name in (plant.name, self.ctrl.name):
            master.slave_steps[name] += 1
        self._armed, self._fail = [], plant._consistent_z

    def _commit(self, k: int, m: int, observed=None):
        """The Python objects' state after steps k .. k + m - 1, as the Python path leaves it."""
        s, st, plant, ctrl, master = self.s, self.store, self.plant, self.ctrl, self.master
        rows = slice(k + 1, k + 1 + m)
        for idx, where, (_, cols) in self._record:
            master._data[rows, idx] = st[where][:m, cols]
        t = float(self.points[k + m])
        plant.x, plant.z, plant.t = st["x"][m - 1].copy(), st["z"][m - 1, : s.nz].copy(), t
        plant._z_current, plant._P_ready = not st["changed"][m - 1], False
        self._jacobian_after(k + m - 1)
        if observed is not None:              # recorded as the plant's get computes them: z made current
            master._data[rows, self._observed[0]] = observed[0][:m]
            plant.z, plant._z_current = observed[1][m - 1].copy(), True
        plant.D, plant.x_ref, plant.r = self.coupled.views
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

    def _jacobian_after(self, k: int):
        """The plant's Jacobian age and key (CompiledLimex._jac_of) after step k (the chunk from
        k0 began at age _age0): as PlantSlave._fresh_jacobian and the C step set them."""
        plant = self.plant
        plant._jac_age = (self._age0 + k - self._k0 + 1) % plant.limex_jacobian_every
        h = float(self.points[k + 1] - self.points[k])
        self.c._jac_of = (h, basic_steps(h, plant.limex_step))

    # -- replays --------------------------------------------------------------------------------
    def _arm(self):
        """Replays of the calls the C made in the step it stopped at (stage, status)."""
        s, stage, status = self.s, self.s.stage, int(self.s.status)
        seq = [("jac", [0] * s.group + [status] if stage == DERIV else [0] * s.ngroups)]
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
            if self._fail is not None:
                fail, self._fail = self._fail, None
                fail()
            yield
        finally:
            for obj, attr, real in self._armed or ():
                setattr(obj, attr, real)
            self._armed = None


def _plant_plan(plant, names):
    """The plant's get plan for names (PlantSlave._plan: state positions or its outputs function), kept as
    its get keeps it."""
    key = tuple(names)
    return plant._plans.get(key) or plant._plans.setdefault(key, plant._plan(key))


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
    if not all(n in plant._x_index for n in routes[plant.name][0]):
        return None                            # the controller reads an observed variable (of z)
    rec = master._record.get(plant.name)
    if rec is not None and not all(n in plant._x_index for n in rec[0]) and type(plant._z_of) is not FastCall:
        return None                            # observed outputs by a solve we cannot map over a chunk
    if not (plant.p.dtype == np.float64 and plant.p.flags.c_contiguous):
        return None
    stepper = ctrl._stepper()
    inputs = routes[plant.name][1][0][1]
    cnames = routes[ctrl.name][0]
    reads = cnames if ctrl.outputs_after_set else master._needed[ctrl.name]
    rec = master._record.get(ctrl.name)
    rec_names = rec[0] if rec is not None and ctrl.outputs_after_set and list(rec[0]) != list(cnames) else None
    plans = (ctrl._planned(inputs, True), ctrl._planned(reads, False),
             ctrl._planned(rec_names, False) if rec_names is not None else None, stepper)
    direct = plans[:2] if rec_names is None else plans[:3]      # one direct call each (cosim/fmi_direct.py)
    if type(stepper) is not DoStep or any(type(p) is not Values for p in direct):
        return None
    return plant, ctrl, coupling, jac, coupling._in_c, plans
