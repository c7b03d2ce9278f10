"""The independent 3-D model's own reading of a scenario file (tests/independent3d.py's inputs).

It reads the YAML with PyYAML alone (blindgrasp's loader, schema, parameter tables and initialiser are
not used, so an error there is not shared): follows `extends:` (mappings merge key by key, anything
else replaces, null removes: the scenario format's rule), converts '<number> deg', fills the
components' documented defaults (g = 9.81 m/s^2, com = 0.5, alpha = 50 1/s, spin viscous with
c_spin = c, M_hat0 = N_hat0 = 0, base_inertia = 0), and solves the `initial:` section itself: the
given values, the free states from their guesses, the conditions (tip gaps dx, their rates dxd, the
slip velocities) = 0 by scipy's root finder on the independent model's own contact geometry.
Only what tests/independent3d.py models is accepted (the paper_3d topology, the paper's tip law,
rolling, spin viscous or free, the law's knowledge bound to the plant); anything else is refused by
name.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import scipy.optimize
import yaml

from independent3d import N_STATE, Finger, Grasp3D, Params, quat_to_matrix

G_DEFAULT = 9.81
TYPES = {"finger1": "SpatialFinger", "finger2": "SpatialFinger", "tip1": "SoftTip3D", "tip2": "SoftTip3D",
         "object": "RigidObject3D", "controller": "BlindGraspController3D"}
CONNECTIONS = [["finger1.tip", "tip1.frame_a"], ["tip1.frame_b", "object.surface1"],
               ["finger2.tip", "tip2.frame_a"], ["tip2.frame_b", "object.surface2"],
               ["finger1.sensor", "controller.sensor1"], ["finger2.sensor", "controller.sensor2"],
               ["controller.torque1", "finger1.torque"], ["controller.torque2", "finger2.torque"]]
# state name -> (first index in the independent model's state, size); quat maps onto R (below)
STATES = {"finger1.q": (0, 2), "finger2.q": (2, 3), "finger1.qd": (5, 2), "finger2.qd": (7, 3),
          "object.x": (10, 3), "object.v": (22, 3), "object.w": (25, 3)}
_DEG = re.compile(r"^\s*([-+0-9.eE]+)\s*deg\s*$")
_ITEM = re.compile(r"^(.*)\[(\d+)\]$")


class ScenarioReadError(ValueError):
    """The independent reader cannot (or will not) read this scenario."""


def load_document(path) -> dict:
    """The scenario file with its `extends:` chain merged (base first)."""
    path = Path(path)
    doc = yaml.safe_load(path.read_text())
    ref = doc.pop("extends", None)
    if ref is None:
        return doc
    return _merge(load_document(path.parent / ref), doc)


def _merge(base: dict, child: dict) -> dict:
    for key, value in child.items():
        if value is None:
            base.pop(key, None)
        elif isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value
    return base


def number(value, where: str) -> float:
    """A number, or '<number> deg' in radians (a YAML '1e-5' without a dot is a string to PyYAML)."""
    if isinstance(value, bool):
        raise ScenarioReadError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        m = _DEG.match(value)
        try:
            return math.radians(float(m.group(1))) if m else float(value)
        except ValueError:
            pass
    raise ScenarioReadError(f"{where}: expected a number or '<number> deg', got {value!r}")


def numbers(value, n: int, where: str) -> list:
    """n numbers from a list (or one number repeated, as a scalar parameter broadcasts)."""
    if not isinstance(value, (list, tuple)):
        return [number(value, where)] * n
    if len(value) != n:
        raise ScenarioReadError(f"{where}: expected {n} numbers, got {value!r}")
    return [number(v, f"{where}[{k + 1}]") for k, v in enumerate(value)]


def params_from_document(doc: dict) -> Params:
    """Every number of the closed loop from the scenario's components section."""
    comps = doc.get("components") or {}
    for name, kind in TYPES.items():
        if (comps.get(name) or {}).get("type") != kind:
            raise ScenarioReadError(f"components.{name}: the independent model needs a {kind} here")
    if doc.get("connections") != CONNECTIONS:
        raise ScenarioReadError(f"connections: the independent model is wired as {CONNECTIONS}")
    fingers = [_finger(comps[f"finger{i}"], f"components.finger{i}", base) for i, base in ((1, False), (2, True))]
    tips = [_tip(comps[f"tip{i}"], f"components.tip{i}") for i in (1, 2)]
    o, c = comps["object"], comps["controller"]
    for key in ("radii", "finger1", "finger2"):
        if key in c:
            raise ScenarioReadError(f"components.controller.{key}: the independent model's law knows the plant "
                                    "exactly (bound knowledge); a separate model of it is not read")
    if c.get("fingers") != ["finger1", "finger2"]:
        raise ScenarioReadError("components.controller.fingers: expected [finger1, finger2]")
    comp = c.get("gravity_compensation", False)
    if not isinstance(comp, bool):
        raise ScenarioReadError("components.controller.gravity_compensation: expected true or false")
    gs = {number(x.get("g", G_DEFAULT), "g") for x in (o, c, comps["finger1"], comps["finger2"])}
    if len(gs) != 1:
        raise ScenarioReadError(f"components: one gravity for every component, got {sorted(gs)}")
    w = "components.controller"
    N0 = numbers(c.get("N_hat0", 0.0), 3, f"{w}.N_hat0")
    return Params(
        fingers=tuple(fingers), r=tuple(t["r"] for t in tips), k=tuple(t["k"] for t in tips),
        c=tuple(t["c"] for t in tips), alpha=tuple(t["alpha"] for t in tips),
        c_spin=tuple(t["c_spin"] for t in tips), M=number(o["M"], "components.object.M"),
        inertia=tuple(numbers(o["inertia"], 3, "components.object.inertia")),
        l=(number(o["l1"], "components.object.l1"), number(o["l2"], "components.object.l2")), g=gs.pop(),
        f_d=number(c["f_d"], f"{w}.f_d"), c_joint=tuple(numbers(c["c"], 2, f"{w}.c")),
        c_q20=number(c["c_q20"], f"{w}.c_q20"), gamma_M=number(c["gamma_M"], f"{w}.gamma_M"),
        gamma_N=tuple(numbers(c["gamma_N"], 2, f"{w}.gamma_N")), gamma_N0=number(c["gamma_N0"], f"{w}.gamma_N0"),
        M_hat0=number(c.get("M_hat0", 0.0), f"{w}.M_hat0"), N_hat0=tuple(N0), gravity_compensation=comp)


def _finger(f: dict, where: str, base_joint: bool) -> Finger:
    if f.get("base_joint", False) is not base_joint or len(f.get("lengths", ())) != 2:
        raise ScenarioReadError(f"{where}: the independent model has two links per finger, a base joint on "
                                "finger 2 only")
    inertias = f["inertias"]
    if not (isinstance(inertias, list) and len(inertias) == 2):
        raise ScenarioReadError(f"{where}.inertias: expected one (I_X, I_Y, I_Z) per link")
    return Finger(lengths=numbers(f["lengths"], 2, f"{where}.lengths"),
                  masses=numbers(f["masses"], 2, f"{where}.masses"),
                  inertias=[numbers(I, 3, f"{where}.inertias[{j + 1}]") for j, I in enumerate(inertias)],
                  com=numbers(f.get("com", 0.5), 2, f"{where}.com"),
                  base=numbers(f.get("base", 0.0), 3, f"{where}.base"),
                  handedness=int(number(f.get("handedness", 1), f"{where}.handedness")), base_joint=base_joint,
                  base_inertia=number(f.get("base_inertia", 0.0), f"{where}.base_inertia"))


def _tip(t: dict, where: str) -> dict:
    for key, allowed in (("law", "paper"), ("contact", "rolling")):
        if t.get(key, allowed) != allowed:
            raise ScenarioReadError(f"{where}.{key}: the independent model has {key} {allowed} only")
    spin = t.get("spin", "viscous")
    if spin not in ("viscous", "free"):
        raise ScenarioReadError(f"{where}.spin: the independent model has spin viscous or free, got {spin!r}")
    c = number(t["c"], f"{where}.c")
    c_spin = number(t.get("c_spin", c), f"{where}.c_spin") if spin == "viscous" else 0.0
    return dict(r=number(t["r"], f"{where}.r"), k=number(t["k"], f"{where}.k"), c=c,
                alpha=number(t.get("alpha", 50.0), f"{where}.alpha"), c_spin=c_spin)


def _entries(section: dict, where: str):
    """(name, value) of one state each: a vector entry expands to name[1..n]."""
    for name, value in (section or {}).items():
        if isinstance(value, list):
            for k, v in enumerate(value):
                yield f"{name}[{k + 1}]", number(v, f"{where}.{name}[{k + 1}]")
        else:
            yield name, number(value, f"{where}.{name}")


def _index(name: str, where: str):
    """The independent model's state index of `name` ('finger2.q[3]'), or ('quat', k) for object.quat[k]."""
    m = _ITEM.match(name)
    base, k = (m.group(1), int(m.group(2))) if m else (name, 1)
    if base == "object.quat" and 1 <= k <= 4:
        return "quat", k - 1
    if base in STATES and 1 <= k <= STATES[base][1]:
        return STATES[base][0] + k - 1
    raise ScenarioReadError(f"{where}: '{name}' is not a state the independent model knows")


def initial_state(doc: dict, model: Grasp3D) -> np.ndarray:
    """The consistent initial state of the `initial:` section (states not named start at 0, the
    estimators at M_hat0, N_hat0), the conditions solved to 1e-15 of their scale."""
    ini = doc.get("initial") or {}
    X = np.zeros(N_STATE)
    quat = np.zeros(4)
    given = dict(_entries(ini.get("values"), "initial.values"))
    free = dict(_entries(ini.get("free"), "initial.free"))
    for name, v in {**given, **free}.items():
        idx = _index(name, "initial")
        if isinstance(idx, tuple):
            if name in free:
                raise ScenarioReadError(f"initial.free.{name}: the orientation is not solved for here")
            quat[idx[1]] = v
        else:
            X[idx] = v
    if np.linalg.norm(quat) == 0:
        raise ScenarioReadError("initial.values.object.quat: the plate's orientation is not given")
    X[13:22] = quat_to_matrix(quat).T.ravel()                  # column-stacked
    P = model.par
    X[28:32] = [P.M_hat0, *P.N_hat0]
    conds = list(ini.get("conditions") or [])
    if len(conds) != len(free):
        raise ScenarioReadError(f"initial: {len(conds)} conditions for {len(free)} free states")
    if not free:
        return X
    idx = [_index(n, "initial.free") for n in free]
    unknown = [c for c in conds if c not in model.condition_names]
    if unknown:
        raise ScenarioReadError(f"initial.conditions: {unknown} not among {model.condition_names}")
    rows = [model.condition_names.index(c) for c in conds]

    def fun(w):
        Xw = X.copy()
        Xw[idx] = w
        res, jac = model.conditions(Xw)
        return np.array(res).ravel()[rows], np.array(jac)[rows][:, idx]

    sol = scipy.optimize.root(fun, X[idx], jac=True, method="hybr", options={"xtol": 1e-15})
    X[idx] = sol.x
    res = fun(sol.x)[0]
    if np.max(np.abs(res)) > 1e-15:                          # gaps [m], rates [m/s]: scale 1e-2
        raise ScenarioReadError(f"initial.conditions {conds}: not solved ({sol.message}; residual {res})")
    return X


def output_grid(doc: dict) -> np.ndarray:
    """The output instants 0, dt, ..., stop_time of the simulation section."""
    sim = doc.get("simulation") or {}
    stop, dt = number(sim["stop_time"], "simulation.stop_time"), number(sim["output_interval"],
                                                                          "simulation.output_interval")
    n = int(round(stop / dt))
    if abs(n * dt - stop) > 1e-12 * stop:
        raise ScenarioReadError("simulation: stop_time must be a multiple of output_interval here")
    return np.linspace(0.0, stop, n + 1)


def read(path):
    """(the merged document, the independent model, its initial state, its output grid) of a file."""
    doc = load_document(path)
    model = Grasp3D(params_from_document(doc))
    return doc, model, initial_state(doc, model), output_grid(doc)
