"""What a blind-grasp controller may know of the plant: the finger kinematics and the tip radii.

Shared by BlindGraspController (2-D, eqs. 18-20) and BlindGraspController3D (eqs. 52-56): both read
only the joint sensors and know nothing of the object (the point of blind grasping), so what they
know, how it is bound to the plant, and the one exported law(y, p, c) live here once
(GraspController).
"""
from __future__ import annotations

import math

import casadi as ca

from .component import Component
from .errors import ModelError
from .parameters import finite, positive
from .ports import JointSensorInput, JointTorqueOutput


class GraspController(Component):
    """Base of the blind-grasp controllers (eqs. 18-20 in 2-D, 52-56 in 3-D): what they may know.

    Knowledge of the plant, one set per finger i of `fingers` (two finger components):
      finger<i>.lengths [m], .masses [kg], .com [-] per link and .base [m]: the controller's model
          of the finger's parameters of those names (the finger's handedness, and a 3-D finger's
          base_joint, are structural: taken from the finger);
      radii[i] [m]: r of the tip on finger i, the component connected to its tip frame that has a
          radius parameter r (a SoftTip or SoftTip3D): found through the connections (bind), so a
          scenario names only the fingers.
    A knowledge parameter not given is *bound* to the plant parameter it describes (Parameter.binding,
    like Modelica's `r = tip1.r`): same value, one symbol in the flattened DAE, so an override or a
    sweep of tip1.r changes the controller's r_1 too. Given (`radii=[...]`, `finger1={"lengths":
    [...]}`), it is the controller's own value: a deliberate model mismatch, listed by
    System.mismatches() when it differs. The law is one CasADi Function law(y, p, c) of the
    controller's own symbols (y = (q_1, q_1', q_2, q_2'), p = every parameter, bound ones included,
    in parameter_list() order, c = q_i(0) captured at t = 0), used in the DAE and exported to the FMU.
    """

    references = ("fingers",)      # scenario names resolved to components
    KNOWLEDGE = (("lengths", "m", "link lengths", positive), ("masses", "kg", "link masses", positive),
                 ("com", "1", "mass-centre fractions", finite), ("base", "m", "base position", finite))
    finger_type = "PlanarFinger"   # what `fingers` must be (in messages)
    base_size = 2                  # entries of a finger's base position
    law_equations = ("", "", "")   # equation numbers of the law, its torques, its estimators

    def _check_fingers(self, fingers, geometry_type):
        """Two finger components whose `geometry` is a geometry_type (the kinematics this law knows)."""
        where = f"component '{self.name}' ({self.type_name})"
        if not isinstance(fingers, (list, tuple)) or len(fingers) != 2:
            n = len(fingers) if isinstance(fingers, (list, tuple)) else fingers
            raise ModelError(f"{where}: needs exactly 2 fingers, got {n!r}")
        for f in fingers:
            if not (isinstance(f, Component) and isinstance(getattr(f, "geometry", None), geometry_type)):
                got = f"'{f.name}' ({f.type_name})" if isinstance(f, Component) else repr(f)
                raise ModelError(f"{where}: 'fingers' must be two {self.finger_type} components (the "
                                 f"objects in Python, their names in a scenario), got {got}")
        if fingers[0] is fingers[1] or fingers[0].name == fingers[1].name:
            raise ModelError(f"{where}: 'fingers' lists '{fingers[0].name}' twice: the law needs two "
                             f"different fingers (finger 1 and finger 2 of the grasp)")
        self.finger_names = [f.name for f in fingers]

    def _radii(self, radii):
        """radii (2): the tip radii r_i, bound to the tips on the fingers by bind() unless given."""
        self._own_radii = radii is not None
        r = self.parameter("radii", radii if self._own_radii else [1.0, 1.0], "m",
                           "tip radii r_i (knowledge of the tips on the fingers)", positive, 2)
        if not self._own_radii:
            for par in self.parameters["radii"]:
                par.value = math.nan              # until bind() finds the tips in the connections
        return r

    def _knowledge(self, i, finger, own):
        """finger<i>.lengths/masses/com/base: symbols of the controller's model of `finger`."""
        pre = f"finger{i}"
        own = self._own_model(pre, own)
        n = len(finger.parameters["lengths"])
        syms = {}
        for key, unit, what, check in self.KNOWLEDGE:
            size = self.base_size if key == "base" else n
            given = key in own
            syms[key] = self.parameter(f"{pre}.{key}", own[key] if given else finger.value(key), unit,
                                       f"finger {i} {what} (knowledge of {finger.name}.{key})", check, size)
            for par, plant in zip(self.parameters[f"{pre}.{key}"], finger.parameters[key]):
                if given:
                    par.describes = plant.name
                else:
                    par.bind(plant)
        return syms

    def _own_model(self, pre, own):
        if own is None:
            return {}
        keys = [k for k, *_ in self.KNOWLEDGE]
        if not isinstance(own, dict) or any(k not in keys for k in own):
            raise ModelError(f"component '{self.name}' ({self.type_name}): '{pre}' is the "
                             f"controller's own model of that finger, a mapping with some of "
                             f"{', '.join(keys)}; got {own!r}")
        return own

    def _fingers(self, fingers, owns, geometry):
        """Each finger's knowledge (finger<i>.*), its sensor<i>/torque<i> ports and q_i(0), in that
        order (the order of the law's p); geometry(syms, finger) -> the controller's chain model."""
        self.geometries, self.link_masses, sensors, torques, q0s = [], [], [], [], []
        for i, (f, own) in enumerate(zip(fingers, owns), start=1):
            syms = self._knowledge(i, f, own)
            self.geometries.append(geometry(syms, f))
            self.link_masses.append(syms["masses"])
            sensor, torque, q0 = self._joint_ports(i, f.n)
            sensors.append(sensor)
            torques.append(torque)
            q0s.append(q0)
        return sensors, torques, q0s

    def _joint_ports(self, i, n):
        """sensor<i> (input), torque<i> (output) of n joints, and q_i(0) captured at t = 0."""
        sensor = self.port(JointSensorInput, f"sensor{i}", size=n)
        torque = self.port(JointTorqueOutput, f"torque{i}", size=n)
        return sensor, torque, self.capture(f"finger{i}.q0", sensor.q)

    def _install_law(self, name, sensors, torques, q0s, u):
        """law(y, p, c) -> u over this component's own symbols; the torques are defined through it."""
        y = ca.vertcat(*[ca.vertcat(s.q, s.qd) for s in sensors])
        p = ca.vertcat(*[par.symbol for par in self.parameter_list()])
        self.law = ca.Function(name, [y, p, ca.vertcat(*q0s)], [u], ["y", "p", "c"], ["u"])
        u_law = self.law(y, p, ca.vertcat(*q0s))     # the DAE uses the law through the same Function
        k = 0
        for tq in torques:
            self.define(tq.u, u_law[k:k + tq.size])
            k += tq.size

    def bind(self, system):
        """radii[i]: the r of the component on finger i's tip frame (bound, or described if own)."""
        for i, fname in enumerate(self.finger_names):
            par = self.parameters["radii"][i]
            tip = tip_on(system, f"{fname}.tip")
            target = tip.parameters["r"][0] if tip is not None else None
            if self._own_radii:
                par.describes = target.name if target else None
            elif target is not None:
                par.bind(target)
            else:
                par.binding = par.describes = None
                par.value = math.nan

    def parameter_vector(self):
        """Numeric values of p, in the order of the law's input p."""
        return [par.value for par in self.parameter_list()]


def tip_on(system, path):
    """The component connected to the port `path` that has a radius parameter r (a tip), or None."""
    for a, b in system.connections:
        for here, there in ((a, b), (b, a)):
            comp = system.components.get(there.component)
            if here.path == path and comp is not None and "r" in comp.parameters:
                return comp
    return None
