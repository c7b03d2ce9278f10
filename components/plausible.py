"""Plausible magnitudes of component parameters: a guard against unit slips and absurd values.

The components check physics (a mass > 0); this table catches what is physical but absurd for a
robot hand — a link 65 m long (millimetres written as metres), an object of 1e300 kg — before the
solver meets it as a singular Jacobian. The ranges are wide on purpose (from a micro-gripper to an
industrial hand); a value outside is refused with its parameter, unit and range, wherever it enters:
a component's constructor (a scenario file, --set, System.add in Python) and simulate(p) both go
through Parameter.validate, which holds the range (Component.parameter attaches it). Keys are
(component type, parameter), a vector parameter's entries each checked; the controller's model of
finger i ("finger<i>.lengths", ...) uses the finger's ranges.
"""
from __future__ import annotations

import math
import re

_FINGER = {
    "lengths": (1e-4, 10.0, "a link length"),
    "masses": (1e-6, 1e3, "a link mass"),
    "inertias": (1e-15, 1e3, "a link inertia"),
    "com": (-1.0, 2.0, "a mass-centre fraction along the link"),
    "base": (-100.0, 100.0, "a base coordinate"),
    "g": (0.0, 100.0, "a gravity acceleration"),
}
_TIP = {
    "r": (1e-4, 1.0, "a tip radius"),
    "k": (1.0, 1e13, "a tip stiffness"),
    "c": (0.0, 1e9, "a tip viscosity"),
    "alpha": (0.0, 1e6, "a Baumgarte gain"),
    "mu_s": (0.0, 1e6, "a friction coefficient"),     # up to 1e6: the mu -> infinity (rolling) limit
    "mu_k": (0.0, 1e6, "a friction coefficient"),
}
_OBJECT = {
    "M": (1e-6, 1e3, "an object mass"),
    "l1": (1e-5, 10.0, "a surface distance"),
    "l2": (1e-5, 10.0, "a surface distance"),
    "h": (1e-5, 10.0, "an object height"),
    "h1": (1e-5, 10.0, "a face extent"),
    "h2": (1e-5, 10.0, "a face extent"),
    "g": _FINGER["g"],
}
_LAW = {
    "f_d": (1e-6, 1e4, "a desired internal force"),
    "c": (0.0, 1e4, "a joint damping gain"),
    "gamma_M": (1e-9, 1e9, "an estimator gain"),
    "gamma_N": (1e-9, 1e9, "an estimator gain"),
    "M_hat0": (-1e3, 1e3, "an initial mass estimate"),
    "g": _FINGER["g"],
    "radii": (1e-4, 1.0, "a tip radius"),
    **{f"finger.{k}": v for k, v in _FINGER.items()},
}
_RIGHT_ANGLE = math.pi / 2 - 1e-9

RANGES: dict[tuple[str, str], tuple[float, float, str]] = {
    **{("PlanarFinger", k): v for k, v in _FINGER.items()},
    **{("SoftTip", k): v for k, v in _TIP.items()},
    **{("RigidTip", k): _TIP[k] for k in ("r", "alpha")},
    **{("RigidObject2D", k): v for k, v in _OBJECT.items()},
    ("RigidObject2D", "I"): (1e-15, 1e3, "an object inertia"),
    ("RigidObject2D", "theta0"): (-_RIGHT_ANGLE, _RIGHT_ANGLE, "a surface inclination (|theta0| < 90 deg)"),
    **{("BlindGraspController", k): v for k, v in _LAW.items()},
    ("ConstantTorque", "u"): (-1e4, 1e4, "a joint torque"),
    # 3-D (Sec. VI): the 2-D magnitudes, and what the third dimension adds
    **{("SpatialFinger", k): v for k, v in _FINGER.items()},
    ("SpatialFinger", "base_inertia"): (0.0, 1e3, "a base-joint inertia"),
    **{("SoftTip3D", k): v for k, v in _TIP.items()},
    ("SoftTip3D", "c_spin"): _TIP["c"],
    **{("RigidObject3D", k): v for k, v in _OBJECT.items()},
    ("RigidObject3D", "inertia"): (1e-15, 1e3, "an object inertia"),
    ("RigidObject3D", "depth"): (1e-5, 10.0, "an object depth"),
    **{("BlindGraspController3D", k): v for k, v in _LAW.items()},
    ("BlindGraspController3D", "c_q20"): _LAW["c"],
    ("BlindGraspController3D", "gamma_N0"): _LAW["gamma_N"],
    ("BlindGraspController3D", "N_hat0"): (-1e4, 1e4, "an initial estimate of N_i or N_0"),
}

# Accepted but physically doubtful: (component type, parameter) -> (above, why); a warning, not an error.
_PAD_MU = (10.0, "no finger pad has mu > 10")
DOUBTFUL: dict[tuple[str, str], tuple[float, str]] = {
    (tip, mu): _PAD_MU for tip in ("SoftTip", "SoftTip3D") for mu in ("mu_s", "mu_k")}

_INDEX = re.compile(r"\[\d+\]$")
_FINGER_I = re.compile(r"^finger\d+\.")


def key_of(component_name: str, parameter_name: str) -> str:
    """'controller.finger1.lengths[2]' of component 'controller' -> 'finger.lengths'."""
    key = parameter_name[len(component_name) + 1:] if parameter_name.startswith(component_name + ".") \
        else parameter_name
    return _FINGER_I.sub("finger.", _INDEX.sub("", key))


def range_of(type_name: str, key: str):
    """(low, high, what) for a parameter, or None if it has no plausibility range."""
    return RANGES.get((type_name, key))


def doubtful(component) -> list[tuple[str, str]]:
    """[(key path, message)] for every value above its DOUBTFUL threshold (accepted, but worth a warning)."""
    out = []
    for par in component.parameter_list():
        label = par.name[len(component.name) + 1:]
        limit = DOUBTFUL.get((component.type_name, key_of(component.name, par.name)))
        if limit is not None and par.value > limit[0]:
            out.append((tuple(_INDEX.sub("", label).split(".")),
                        f"parameter '{label}' = {par.value:g} is above {limit[0]:g}: {limit[1]}"))
    return out
