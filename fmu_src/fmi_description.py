"""The model description the project's slaves write, beyond what pythonfmu 0.7.0 can.

pythonfmu writes no unit, displayUnit, min or max, no UnitDefinitions and only ``Outputs`` in
ModelStructure. This module adds them: variables with unit, display unit and min/max
(:func:`variable_classes`), UnitDefinitions and a complete ModelStructure (:func:`finish`).
(pythonfmu's GUID is random at every build: ``build_facts.stable_guid`` replaces it by a digest
of the final model description.)

Loaded by ``fmi_layer`` (never by its plain name) with pythonfmu's variable classes passed in,
so that it imports nothing of pythonfmu itself.
"""

from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

#: unit name -> base-unit exponents and display units (name -> factor) of UnitDefinitions
UNITS = {
    "1": {"base": {}, "display": {}},
    "rad": {"base": {"rad": 1}, "display": {"deg": 180.0 / math.pi}},
    "1/rad": {"base": {"rad": -1}, "display": {}},
    "1/rad2": {"base": {"rad": -2}, "display": {}},
}


def fmt(x) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(x)) if isinstance(x, float) else str(x)


def variable_classes(Real, Integer):
    """(UnitReal, BoundedInteger): pythonfmu's Real with unit, displayUnit, min and max, and its
    Integer with min and max."""

    class UnitReal(Real):
        def __init__(self, name, unit="1", minimum=None, maximum=None, **kwargs):
            super().__init__(name, **kwargs)
            self.unit, self.minimum, self.maximum = unit, minimum, maximum

        def to_xml(self) -> Element:
            node = super().to_xml()
            real = node.find("Real")
            if self.start is not None:  # pythonfmu's 16 digits do not always round-trip: use 17
                real.set("start", fmt(self.start))
            display = next(iter(UNITS.get(self.unit, {}).get("display", {})), None)
            for key, value in (("unit", self.unit), ("displayUnit", display)):
                if value is not None:
                    real.set(key, value)
            for key, value in (("min", self.minimum), ("max", self.maximum)):
                if value is not None:
                    real.set(key, fmt(float(value)))
            return node

    class BoundedInteger(Integer):
        def __init__(self, name, minimum=None, maximum=None, **kwargs):
            super().__init__(name, **kwargs)
            self.minimum, self.maximum = minimum, maximum

        def to_xml(self) -> Element:
            node = super().to_xml()
            integer = node.find("Integer")
            for key, value in (("min", self.minimum), ("max", self.maximum)):
                if value is not None:
                    integer.set(key, str(int(value)))
            return node

    return UnitReal, BoundedInteger


def bounds(var) -> tuple:
    """(min, max) of a table record: its range's bounds, open or closed (FMI's min/max are
    inclusive: an open bound is the closure, the description says it is open)."""
    return getattr(var, "lo", None), getattr(var, "hi", None)


def _units(root: Element, used: set) -> None:
    pos = next(i for i, c in enumerate(root) if c.tag == "CoSimulation") + 1
    units = Element("UnitDefinitions")
    for name, spec in UNITS.items():
        if name in used:
            unit = SubElement(units, "Unit", name=name)
            SubElement(unit, "BaseUnit", {k: str(v) for k, v in spec["base"].items()})
            for dname, factor in spec["display"].items():
                SubElement(unit, "DisplayUnit", name=dname, factor=fmt(factor))
    root.insert(pos, units)


def _structure(root: Element, index: dict, outputs: dict, initial: dict) -> None:
    root.remove(root.find("ModelStructure"))
    structure = SubElement(root, "ModelStructure")
    for tag, unknowns in (("Outputs", outputs), ("InitialUnknowns", initial)):
        node = SubElement(structure, tag)
        for name in sorted(unknowns, key=index.__getitem__):
            deps = " ".join(str(i) for i in sorted(index[d] for d in unknowns[name]))
            SubElement(node, "Unknown", index=str(index[name]), dependencies=deps)


def finish(root: Element, variables: dict, units: set, outputs: dict, initial: dict) -> Element:
    """Add UnitDefinitions (of the ``units`` used) and replace ModelStructure (the GUID is set by
    ``build_facts.stable_guid`` on the final model description).

    ``variables`` maps each name to its 1-based index in ModelVariables; ``outputs`` and
    ``initial`` map the name of each output / initial unknown to the names of the variables it
    depends on (written in ModelVariables order).
    """
    _units(root, units)
    _structure(root, variables, outputs, initial)
    return root
