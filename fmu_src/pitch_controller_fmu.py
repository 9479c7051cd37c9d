"""PitchController: an FMI 2.0 co-simulation FMU of a PD structural-feedback controller (pythonfmu slave).

Reads the airfoil's structural outputs and writes its external pitch moment:

    moment_ext = -(k_h h + k_alpha alpha + k_hdot hdot + k_alphadot alphadot), clipped to +-limit,

the law of :class:`airfoil_rom.control.PDGains` (the slave computes nothing
itself). Signals are in the AeroelasticAirfoil FMU's units: h/b, alpha [rad],
rates per unit tau = omega_alpha t, moment M/k_alpha. The output follows the
inputs at once (direct feedthrough); the controller has no state, so a
co-simulation master may order the two FMUs either way.

The module name ``pitch_controller_fmu`` is distinct from the airfoil's slave
(pythonfmu loads a script of a given name only once per process). The
``airfoil_rom`` package is bundled in the resources; the host needs numpy and scipy.
"""

from __future__ import annotations

import math
from xml.etree.ElementTree import SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

#: reserved value references of the native status front (see build_fmu.py), not model variables
STATUS_VR = 0x7FFF0000
MESSAGE_VR = 0x7FFF0001

GAINS = {
    "k_h": ("gain on h/b", 0.0),
    "k_alpha": ("gain on alpha [per rad]", 0.5),
    "k_hdot": ("gain on d(h/b)/dtau", 0.0),
    "k_alphadot": ("gain on dalpha/dtau", 0.2),
    "limit": ("saturation of |moment_ext| (M/k_alpha), > 0", 1000.0),
}
MEASUREMENTS = {
    "h": ("measured plunge h/b, positive down", "1"),
    "alpha": ("measured pitch angle, nose up", "rad"),
    "hdot": ("measured plunge rate d(h/b)/dtau", "1"),
    "alphadot": ("measured pitch rate dalpha/dtau", "rad"),
}


class _Real(Real):
    """A Real with a unit (pythonfmu 0.7.0 cannot write one)."""

    def __init__(self, name, unit: str, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        real = node.find("Real")
        real.set("unit", self.unit)
        if self.unit == "rad":
            real.set("displayUnit", "deg")
        if self.start is not None:
            real.set("start", repr(float(self.start)))
        return node


class PitchController(Fmi2Slave):
    author = "airfoil-rom-fmu"
    description = (
        "PD structural feedback for the AeroelasticAirfoil FMU: moment_ext = -(k_h h + k_alpha alpha "
        "+ k_hdot hdot + k_alphadot alphadot), clipped to +-limit. Time tau = omega_alpha t."
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._law = None
        self._message = ""
        self._status = 0
        for name, (desc, start) in GAINS.items():
            setattr(self, name, start)
            self.register_variable(
                _Real(
                    name,
                    "1",
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=desc,
                )
            )
        for name, (desc, unit) in MEASUREMENTS.items():
            setattr(self, name, 0.0)
            self.register_variable(_Real(name, unit, causality=Fmi2Causality.input, description=desc))
        self.moment_ext = 0.0
        self.register_variable(
            _Real(
                "moment_ext",
                "1",
                causality=Fmi2Causality.output,
                getter=self._moment,
                description="pitch moment command M/k_alpha about the elastic axis, nose up",
            )
        )

    def _gains(self):
        import airfoil_rom.control as control

        return control.PDGains(**{name: getattr(self, name) for name in GAINS})

    def _moment(self) -> float:
        try:
            law = self._law or self._gains()
            vals = [getattr(self, n) for n in MEASUREMENTS]
            if not all(math.isfinite(v) for v in vals):
                raise ValueError("a measurement is not finite")
            return law.moment(*vals)
        except Exception as exc:  # an FMU must not raise into its host
            self._fail(f"PitchController: {exc}")
            return 0.0

    def _fail(self, message: str) -> None:
        self._status, self._message = int(Fmi2Status.error), message
        self.log(message.replace("%", "%%"), Fmi2Status.error)

    def exit_initialization_mode(self):
        try:
            self._law = self._gains()
        except ValueError as exc:
            self._fail(f"PitchController: invalid parameter: {exc}")
            return False
        return True

    # the status front asks for the worst status of the last call and its message
    def get_integer(self, vrs):
        if len(vrs) == 1 and vrs[0] == STATUS_VR:
            status, self._status = self._status, 0
            return [status]
        return super().get_integer(vrs)

    def get_string(self, vrs):
        if len(vrs) == 1 and vrs[0] == MESSAGE_VR:
            return [self._message]
        return super().get_string(vrs)

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options: dict = dict()):  # noqa: B006 (pythonfmu's signature)
        root = super().to_xml(model_options)
        children = list(root)
        pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        units = root.makeelement("UnitDefinitions", {})
        SubElement(units, "Unit", name="1")
        rad = SubElement(units, "Unit", name="rad")
        SubElement(rad, "BaseUnit", rad="1")
        SubElement(rad, "DisplayUnit", name="deg", factor=repr(180.0 / math.pi))
        root.insert(pos, units)
        old = root.find("ModelStructure")
        root.remove(old)
        structure = SubElement(root, "ModelStructure")
        index = {v.name: vr + 1 for vr, v in self.vars.items()}
        deps_in = " ".join(str(index[n]) for n in MEASUREMENTS)
        SubElement(
            SubElement(structure, "Outputs"), "Unknown", index=str(index["moment_ext"]), dependencies=deps_in
        )
        deps_init = " ".join(sorted((str(index[n]) for n in list(GAINS) + list(MEASUREMENTS)), key=int))
        SubElement(
            SubElement(structure, "InitialUnknowns"),
            "Unknown",
            index=str(index["moment_ext"]),
            dependencies=deps_init,
        )
        return root
