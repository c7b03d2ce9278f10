"""The checks of a sweep's cases before any runs, and what a worker is sent for one: the face's
side of the sweep file (blindgrasp/sweep/spec.py), a mixin of Sweep.

Every planned case is loaded as `blindgrasp run` would load it (schema, components, the flattened
system's parameter names); each structure (the base with a case's structural overrides) is prepared
once in the driver; each changed component is built once per distinct set of its own values.
"""
from __future__ import annotations

import copy
import hashlib
import json
import os
from typing import TYPE_CHECKING

from blindgrasp.errors import ScenarioError
from blindgrasp.extends import Origins, shown
from blindgrasp.overrides import apply_override
from blindgrasp.scenario import Scenario, ScenarioModel

from .case import TEST_ABORT, candidates

if TYPE_CHECKING:
    from .spec import Case


class CaseChecks:
    """Needs of the class it is mixed into: base, base_source, fixed, axes, path, where(), planned(),
    units, _checked."""

    def scenario(self, overrides) -> Scenario:
        data, origins = copy.deepcopy(self.base), Origins(source=self.base_source)
        for item in overrides:
            apply_override(data, origins, item, ScenarioModel)
        return Scenario.from_dict(data, self.base_source, list(overrides), origins)

    def split(self, overrides) -> tuple[dict, list[str]]:
        """(parameter name -> value, structural overrides) of a case. A numeric component override is
        a parameter value when the structure's flattened system has that parameter, else structural
        (an integer choice, or the controller's own value of a bound knowledge parameter)."""
        cand, rest = candidates(overrides)
        known = self.structure(tuple(rest))
        moved = {item for name, (_, item) in cand.items() if name not in known["names"]}
        if moved:
            rest = [item for item in overrides if item in moved or item in rest]
            self.structure(tuple(rest))
        return {n: v for n, (v, item) in cand.items() if item not in moved}, rest

    def structure(self, key: tuple) -> dict:
        """The base with structural overrides `key`, prepared once (build, flatten; no compiling):
        its parameter names and units."""
        if key not in self._checked:
            from blindgrasp.runner import prepare
            prepared = prepare(self.scenario(list(key)))
            units = {f"initial.values.{k}": u for k, u in prepared.units.items()}        # states' units
            units.update({f"components.{r['name']}": r["unit"] for r in prepared.system.parameter_table()})
            self._checked[key] = {"names": set(prepared.parameters), "units": units}
        return self._checked[key]

    def task(self, case: Case) -> dict:
        """What a worker needs to run a case: no file, so that a remote worker needs only the package."""
        params, structural = self.split(case.overrides)
        return {"base": self.base, "base_sha": self.base_sha, "source": self.base_source,
                "structural": structural, "params": params,
                "test_abort": _test_hook(case.overrides)}

    @property
    def base_sha(self) -> str:
        return hashlib.sha256(json.dumps(self.base, sort_keys=True, default=str).encode()).hexdigest()

    def check(self):
        """Check every planned case before any runs: its overrides against the schema, its values
        against the components (built), its parameter names against the flattened system. The first
        bad case raises a ScenarioError naming the sweep file, the axis and the case."""
        built = {}
        for case in self.planned():
            try:
                scenario = self.scenario(case.overrides)
                params, _ = self.split(case.overrides)
                _build_touched(scenario, params, built)
            except ScenarioError as err:
                raise ScenarioError(self._case_error(case, err)) from None
        for a in self.axes:
            units = {s["units"].get(p, "") for s in self._checked.values() for p in a.paths}
            self.units[a.label] = units.pop() if len(units) == 1 else ""

    def _case_error(self, case: Case, err) -> str:
        msg = str(err)
        culprit = None
        for a in self.axes:
            if a.label in case.values and any(item in msg for item in a.overrides(case.values[a.label])):
                culprit = a
        if culprit is None:                       # find the axis whose value alone is refused
            for a in self.axes:
                if a.label not in case.values:
                    continue
                try:
                    sc = self.scenario(self.fixed + a.overrides(case.values[a.label]))
                    _build_touched(sc, candidates(sc.overrides)[0], {})
                except ScenarioError:
                    culprit = a
                    break
        axis = f"axis '{culprit.label}' = {case.values[culprit.label]!r}" if culprit else "the sweep's set:"
        at = self.where("axes", culprit.label) if culprit else shown(self.path)
        return f"{at}: {axis}, case {case.key} ({', '.join(case.overrides) or 'no overrides'}): {msg}"


def _test_hook(overrides) -> str | None:
    """Tests only: $BLINDGRASP_SWEEP_TEST_ABORT = abort:ITEM or hang:ITEM, for the case with override ITEM."""
    what, _, item = os.environ.get(TEST_ABORT, "").partition(":")
    return what if item and item in overrides else None


def _build_touched(scenario: Scenario, params: dict, built: dict):
    """Construct the components a case changes, so that the components check its values (a negative
    stiffness, mu_k > mu_s), each once per distinct set of its values; references (a controller's
    fingers) are taken from the base system, built once. Structural changes are built whole by
    Sweep.structure."""
    touched = sorted({name.split(".")[0] for name in params})
    if not touched:
        return
    specs = scenario.model.components
    for name in touched:                  # a component's checks see its own values only
        key = (name, repr(sorted(specs[name].items())))
        if key not in built:
            if "system" not in built:
                built["system"] = scenario.build()
            scenario._component(name, specs[name], built["system"])
            built[key] = True
