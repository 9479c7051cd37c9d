"""AeroelasticAirfoil: an FMI 2.0 co-simulation FMU of the Zhao & Hu (2004) airfoil (pythonfmu slave).

The slave is an adapter: it declares the FMI variables, validates, and calls the
library ``airfoil_rom`` (its :mod:`airfoil_rom.fmu_adapter` session); it computes
no physics of its own. ``python build_fmu.py`` turns this script into
``dist/AeroelasticAirfoil.fmu``.

Model
-----
A typical section in plunge and pitch with a freeplay + cubic pitch spring,
coupled to a 2-D unsteady vortex lattice reduced to R aerodynamic eigenmodes
with a static correction. Time is the dimensionless tau = omega_alpha t: the
communication points and step sizes given to the FMU are in tau. Each
communication step is integrated exactly over its length by the library's
exponential (ETDRK4) integrator, with internal steps no longer than
``max_step`` and the switching instants alpha = +-alpha_s located exactly; the
inputs are held constant over a step. Driven with a constant communication
step dt, the FMU reproduces ``airfoil_rom.simulate(..., dt_out=dt,
h_max=max_step)`` bit for bit.

Host requirements
-----------------
The FMU runs in the importer's Python interpreter (pythonfmu's binary does not
link libpython; it uses the host process's Python):

* a CPython 3.10-3.13 (the versions pythonfmu 0.7.0's binary works with),
  Linux x86-64 (``binaries/linux64``; the ``win64`` binary is pythonfmu's own,
  without the status front described below);
* ``numpy`` and ``scipy`` in that environment (``platformdirs`` is optional:
  without it the cache of non-default lattices goes to ``~/.cache/airfoil-rom``;
  ``$AIRFOIL_ROM_CACHE`` overrides, ``=off`` disables it).

``airfoil_rom`` itself and ``pythonfmu`` are bundled in ``resources/``. The
bundled ``airfoil_rom`` is imported under a private module name derived from
its source digest, so an ``airfoil_rom`` that the host has already imported (or
another version installed there) neither shadows it nor is disturbed by it.
Python importers (fmpy, libcosimpy, ...) need nothing else.

A non-Python importer must provide the interpreter itself. On Linux, start it
with ``LD_PRELOAD=<prefix>/lib/libpython3.X.so.1.0`` (a CPython built with
``--enable-shared``), ``PYTHONHOME=<prefix>`` (else the embedded interpreter
may take another Python's standard library, found on ``PATH``) and
``PYTHONPATH`` pointing at the site-packages that hold numpy and scipy.

pythonfmu loads a slave script's module once per process, by name: two FMUs
whose scripts share a module name cannot be used in one process. This script's
module name, ``aeroelastic_airfoil_fmu``, is meant to be unique.

Errors
------
Every FMI entry point catches its exceptions: an invalid parameter (NaN, inf
or out of range, including n_modes that splits a complex pair of wake modes)
is reported at fmi2ExitInitializationMode, or at the fmi2SetReal that changes
U during the run, as fmi2Error with a message naming the parameter and its
valid range; a failed step (e.g. a divergent motion reaching the library's
bound |alpha| = 60 deg or |h/b| = 100) as fmi2Error from fmi2DoStep, the
outputs holding the state at the bound. The instance stays usable for
fmi2GetXXX, fmi2SetFMUstate, fmi2Terminate, fmi2Reset and fmi2FreeInstance.
pythonfmu's own binary cannot return fmi2Error (an exception becomes fmi2Fatal
and frees the instance); the build puts a small native front in front of it
that returns the status the slave recorded during each call and passes the
error message (``get_string`` on the reserved value reference
:data:`MESSAGE_VR`, not a model variable) to the importer's logger even with
debug logging off. The front and the slave share a small channel in memory
(:class:`_Channel`, bound through ``set_string`` on :data:`CHANNEL_VR`): the
slave keeps its recorded status there, so the front reads it without a call
into Python (without the channel it asks ``get_integer`` on :data:`STATUS_VR`),
and the slave publishes its outputs there after each step, so that an
fmi2GetReal of outputs is answered from memory until the next call that may
change them (a set of an input or of U, a step, a state restore, a reset...),
which the front marks before passing it on. The front also
stops pythonfmu 0.7.0's library from writing into freed memory at process exit
(its static Python-state holder is reset from an ELF destructor after the C++
exit handlers destroyed it), which otherwise aborts hosts at exit at random
("corrupted double-linked list" from a later free). Without the front, a C host
running this FMU aborted at every exit here, and fmpy processes at some; the
aborts at exit reported upstream (pythonfmu #202, #228) are probably this.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib
import importlib.util
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

MODEL_NAME = "AeroelasticAirfoil"
#: Reserved value references of the status channel to the native front (not model variables).
STATUS_VR = 0x7FFF0000
MESSAGE_VR = 0x7FFF0001
#: Reserved value reference on which the front hands over the address of its shared channel.
CHANNEL_VR = 0x7FFF0002
#: The channel's tag ("ARF2"), written by the slave once it has bound the channel.
CHANNEL_MAGIC = 0x41524632
#: Output slots in the channel (the front serves fmi2GetReal of these from memory).
CHANNEL_SLOTS = 16
#: Folders inside the FMU's resources.
PACKAGE_DIR = "airfoil_rom"
DATA_DIR = "airfoil_fmu_data"
BUILD_INFO = "build.json"

#: (name, unit, displayUnit) of the model description's UnitDefinitions
UNITS = {
    "1": {"base": {}, "display": {}},
    "rad": {"base": {"rad": 1}, "display": {"deg": 180.0 / math.pi}},
    "1/rad2": {"base": {"rad": -2}, "display": {}},
}


@dataclass(frozen=True)
class Var:
    """One model variable: description, unit (Reals), display unit, FMI min/max, kind."""

    description: str
    unit: str | None = "1"
    display: str | None = None
    min: float | None = None
    max: float | None = None
    kind: str = "real"  # "real" | "integer" | "boolean"


_ANGLE = dict(unit="rad", display="deg")

PARAMETERS = {
    "mu": Var("mass ratio m/(pi rho b^2); valid range (0, inf)"),
    "a": Var("elastic axis position from mid-chord in semichords, positive aft; valid range (-1, 1)"),
    "x_alpha": Var("mass centre behind the elastic axis in semichords; valid range |x_alpha| < r_alpha"),
    "r_alpha": Var("radius of gyration about the elastic axis in semichords; valid range (0, inf)"),
    "omega_ratio": Var("uncoupled frequency ratio omega_h/omega_alpha; valid range (0, inf)"),
    "alpha_s": Var(
        "freeplay half-width of the pitch spring (slack for |alpha| <= alpha_s); valid range [0, 0.5] rad",
        min=0.0,
        max=0.5,
        **_ANGLE,
    ),
    "eta_k": Var(
        "cubic-to-linear pitch stiffness ratio k_n_alpha/k_alpha; valid range [0, 1e6] rad^-2",
        unit="1/rad2",
        min=0.0,
        max=1e6,
    ),
    "U": Var(
        "reduced velocity U_inf/(b omega_alpha); valid range (0, 1000]; tunable: a change "
        "during the run re-assembles the system and continues from the current state "
        "(default 0.3 U_L, U_L the linear flutter speed of the default model)",
        max=1000.0,
    ),
    "n_modes": Var(
        "R, retained aerodynamic eigenmodes (closest to the origin); valid range "
        "[1, n_wake], and R must not split a complex-conjugate pair of modes",
        unit=None,
        min=1,
        max=4000,
        kind="integer",
    ),
    "static_correction": Var(
        "include the static correction of the truncated wake modes (Eq. 29)", unit=None, kind="boolean"
    ),
    "n_chord": Var(
        "M, bound vortex elements on the chord; valid range [2, 400] (the default "
        "lattice's basis is shipped, another is computed and cached on first use)",
        unit=None,
        min=2,
        max=400,
        kind="integer",
    ),
    "n_wake": Var(
        "free wake elements of length 2/M; valid range [2, 4000]", unit=None, min=2, max=4000, kind="integer"
    ),
    "relaxation": Var("relaxation w of the last wake element; valid range (0, 1)"),
    "h0": Var("initial plunge h/b, positive down; valid range [-100, 100]", min=-100.0, max=100.0),
    "alpha0": Var(
        "initial pitch angle, nose up; valid range [-60, 60] deg", min=-math.pi / 3, max=math.pi / 3, **_ANGLE
    ),
    "hdot0": Var("initial plunge rate d(h/b)/dtau, tau = omega_alpha t; any finite value"),
    "alphadot0": Var("initial pitch rate dalpha/dtau (rad per unit tau); any finite value", **_ANGLE),
    "max_step": Var(
        "integrator accuracy setting h_max: the largest internal step in tau of the "
        "exponential (ETDRK4) integrator, each communication step being split into "
        "equal steps no longer than this; linear and pure-freeplay cases are exact "
        "for any value; valid range (0, 10]",
        max=10.0,
    ),
}

INPUTS = {
    "force_ext": Var(
        "external plunge force F b/k_alpha (positive down; the plunge row of the "
        "dimensionless right-hand side of Eq. 6), held over a communication step"
    ),
    "moment_ext": Var(
        "external pitch moment M/k_alpha about the elastic axis (nose up; the "
        "pitch row of the right-hand side of Eq. 6), held over a communication "
        "step"
    ),
    "gust": Var(
        "vertical gust velocity w_g/U_inf, positive up, uniform over the chord "
        "(long-wavelength form), added to the downwash of Eq. 33; held over a "
        "communication step, so a change is a step: h and alpha stay continuous, "
        "hdot, alphadot and the aerodynamic states jump by the sharp-edged gust's "
        "impulsive load (the input derivative is removed by a change of state "
        "variable; no input interpolation)"
    ),
}

OUTPUTS = {
    "h": Var("plunge displacement h/b, positive down"),
    "alpha": Var("pitch angle, nose up", **_ANGLE),
    "hdot": Var("plunge rate d(h/b)/dtau, tau = omega_alpha t"),
    "alphadot": Var("pitch rate dalpha/dtau (rad per unit tau)", **_ANGLE),
    "lift": Var("lift coefficient c_l = L/(rho U_inf^2 b), positive up"),
    "moment": Var(
        "aerodynamic moment coefficient c_m = M_ea/(2 rho U_inf^2 b^2) about the elastic axis, nose up"
    ),
    "Qh": Var("generalised aerodynamic plunge force of Eq. (6), -L b/k_alpha"),
    "Qa": Var("generalised aerodynamic pitch moment of Eq. (6), M_ea/k_alpha"),
}
#: position of each output in the library's output_values() (checked against OUTPUT_NAMES)
_OUTPUT_INDEX = {name: i for i, name in enumerate(OUTPUTS)}
#: outputs that depend on the inputs at the same instant (through the state derivative)
FEEDTHROUGH_OUTPUTS = ("lift", "moment", "Qh", "Qa")
#: outputs that the gust input changes at once (the state offset y = y_hat + T_g gust)
GUST_FEEDTHROUGH = ("hdot", "alphadot")
#: initial value of each structural output: the parameter it equals
INITIAL_FROM = {"h": "h0", "alpha": "alpha0", "hdot": "hdot0", "alphadot": "alphadot0"}

MODEL_DESCRIPTION = (
    "Aeroelastic typical-section airfoil in plunge and pitch with a freeplay + cubic pitch spring, "
    "coupled to a reduced-order (R-mode) continuous-time unsteady vortex-lattice model "
    "(Zhao & Hu, J. Sound Vib. 276 (2004) 491-510). Dimensionless: time is tau = omega_alpha t, "
    "lengths in semichords b, speed U = U_inf/(b omega_alpha). Runs in the importer's Python "
    "(numpy and scipy needed there)."
)

_PHASES = ("instantiated", "initialization", "step", "error", "terminated")


class _Channel(ctypes.Structure):
    """Memory shared with the native front (its ``Channel``: the same layout).

    ``status`` is the worst status the slave recorded during the current call;
    the front reads and clears it after every call, which saves the
    ``get_integer(STATUS_VR)`` call into Python. ``value[:n]`` hold the outputs
    ``vr[:n]`` at the current state when ``valid`` is set: the slave publishes
    them after a step, and the front clears ``valid`` before passing on any
    call that may change the state, inputs or parameters, so that an
    fmi2GetReal of outputs is answered from memory with the values the slave
    would return. The front owns the memory (one per instance, freed with it).
    """

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("status", ctypes.c_int32),
        ("valid", ctypes.c_int32),
        ("n", ctypes.c_int32),
        ("vr", ctypes.c_uint32 * CHANNEL_SLOTS),
        ("value", ctypes.c_double * CHANNEL_SLOTS),
    ]


def _fmt(x) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(x)) if isinstance(x, float) else str(x)


class _UnitReal(Real):
    """A Real with unit, displayUnit, min and max (from a :class:`Var`), which pythonfmu 0.7.0
    cannot write."""

    def __init__(self, name, var: Var, **kwargs):
        super().__init__(name, **kwargs)
        self.var = var

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.start is not None:  # pythonfmu's 16 digits do not always round-trip: use 17
            real.set("start", _fmt(self.start))
        v = self.var
        for key, value in (
            ("unit", v.unit),
            ("displayUnit", v.display),
            ("min", v.min),
            ("max", v.max),
        ):
            if value is not None:
                real.set(key, _fmt(value))
        return node


class _BoundedInteger(Integer):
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


class _SerializedState:
    """Bytes from fmi2DeSerializeFMUstate, decoded by the instance that sets them."""

    def __init__(self, data: bytes):
        self.data = data


def _read_build_info(resources) -> dict:
    if not resources:
        return {}
    path = Path(resources) / DATA_DIR / BUILD_INFO
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _source_digest(package: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(package.rglob("*.py")):
        h.update(f.relative_to(package).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def load_library(resources):
    """The ``airfoil_rom.fmu_adapter`` module the FMU runs on.

    From the copy of ``airfoil_rom`` bundled in ``resources``, imported under the
    private name ``_airfoil_rom_fmu_<digest>`` so that an ``airfoil_rom`` the host
    has imported neither shadows it nor is touched; only the modules the adapter
    needs are imported (the package's ``__init__``, which imports everything -
    scipy.optimize among it - is not run). Without a bundled copy (the slave used
    from the source tree), the installed ``airfoil_rom``.
    """
    package = Path(resources) / PACKAGE_DIR if resources else None
    if package is None or not (package / "fmu_adapter.py").is_file():
        import airfoil_rom.fmu_adapter

        return airfoil_rom.fmu_adapter
    digest = _read_build_info(resources).get("source_digest") or _source_digest(package)
    name = f"_airfoil_rom_fmu_{digest[:16]}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, package / "__init__.py", submodule_search_locations=[str(package)]
        )
        sys.modules[name] = importlib.util.module_from_spec(spec)
    try:
        return importlib.import_module(name + ".fmu_adapter")
    except BaseException:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            del sys.modules[key]
        raise


class AeroelasticAirfoil(Fmi2Slave):
    """The FMU's slave class (see the module docstring)."""

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1000.0, step_size=0.05)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = MODEL_NAME
        self.description = MODEL_DESCRIPTION
        self.author = "airfoil-rom-fmu contributors"
        self.license = "MIT"
        self._build = _read_build_info(self.resources)
        self.version = self._build.get("library_version")
        self._channel = None  # bound by the native front (set_string on CHANNEL_VR)
        self._status = 0
        self._message = ""
        self._phase = "instantiated"
        self._start_time = 0.0
        self._session = None
        self._pre_session = None  # built in initialization mode for initial outputs
        self._adapter = None
        self._warned_time = False
        self._values = self._default_values()
        self._kind = {}
        self._register_all()
        vr_of = {v.name: vr for vr, v in self.vars.items()}
        self._output_vrs = [vr_of[name] for name in OUTPUTS]
        self._output_slot = {vr_of[name]: i for name, i in _OUTPUT_INDEX.items()}

    # -- set-up -------------------------------------------------------------
    def _default_values(self) -> dict:
        """Start values: recorded by build_fmu.py from the library (U = 0.3 U_L computed there)."""
        defaults = self._build.get("parameter_defaults")
        if defaults is None:  # not built by build_fmu.py: ask the library (~0.3 s for U_L)
            adapter = self._library()
            defaults = adapter.parameter_defaults()
        values = {name: defaults[name] for name in PARAMETERS}
        values.update(force_ext=0.0, moment_ext=0.0, gust=0.0)
        return values

    def _register_all(self) -> None:
        def getter(name):
            return lambda: self._values[name]

        for name, var in PARAMETERS.items():
            variability = Fmi2Variability.tunable if name == "U" else Fmi2Variability.fixed
            common = dict(
                causality=Fmi2Causality.parameter,
                variability=variability,
                initial=Fmi2Initial.exact,
                description=var.description,
                getter=getter(name),
            )
            if var.kind == "real":
                sv = _UnitReal(name, var, **common)
            elif var.kind == "integer":
                sv = _BoundedInteger(name, minimum=var.min, maximum=var.max, **common)
            else:
                sv = Boolean(name, **common)
            self._kind[name] = var.kind
            self.register_variable(sv)
        for name, var in INPUTS.items():
            self._kind[name] = "input"
            self.register_variable(
                _UnitReal(
                    name,
                    var,
                    causality=Fmi2Causality.input,
                    variability=Fmi2Variability.continuous,
                    description=var.description,
                    getter=getter(name),
                )
            )
        for name, var in OUTPUTS.items():
            self._kind[name] = "output"
            self.register_variable(
                _UnitReal(
                    name,
                    var,
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    description=var.description,
                    getter=lambda n=name: self._output(n),
                )
            )

    def _library(self):
        if self._adapter is None:
            adapter = load_library(self.resources)
            if tuple(adapter.OUTPUT_NAMES) != tuple(OUTPUTS):  # get_real indexes by position
                raise RuntimeError(f"the library's outputs {adapter.OUTPUT_NAMES} are not the FMU's")
            self._adapter = adapter
        return self._adapter

    def _search_dirs(self) -> list[str]:
        return [str(Path(self.resources) / DATA_DIR)] if self.resources else []

    # -- model description ----------------------------------------------------
    def to_xml(self, model_options: dict = dict()) -> Element:  # noqa: B006 (pythonfmu's signature)
        """pythonfmu's model description plus UnitDefinitions and a complete ModelStructure."""
        root = super().to_xml(model_options)
        children = list(root)
        pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        units = Element("UnitDefinitions")
        for name, spec in UNITS.items():
            unit = SubElement(units, "Unit", name=name)
            SubElement(unit, "BaseUnit", {k: str(v) for k, v in spec["base"].items()})
            for dname, factor in spec["display"].items():
                SubElement(unit, "DisplayUnit", name=dname, factor=_fmt(factor))
        root.insert(pos, units)

        old = root.find("ModelStructure")
        root.remove(old)
        structure = SubElement(root, "ModelStructure")
        index = {v.name: vr + 1 for vr, v in self.vars.items()}  # 1-based, in ModelVariables order
        inputs = " ".join(str(index[n]) for n in INPUTS)
        outputs = SubElement(structure, "Outputs")
        for name in OUTPUTS:
            deps = inputs if name in FEEDTHROUGH_OUTPUTS else ""
            if name in GUST_FEEDTHROUGH:
                deps = str(index["gust"])
            SubElement(outputs, "Unknown", index=str(index[name]), dependencies=deps)
        initial = SubElement(structure, "InitialUnknowns")
        load_deps = [index[n] for n in PARAMETERS if n != "max_step"] + [index[n] for n in INPUTS]
        for name in OUTPUTS:
            if name in INITIAL_FROM:
                deps = str(index[INITIAL_FROM[name]])
                if name in GUST_FEEDTHROUGH:
                    deps = " ".join(str(i) for i in sorted((index[INITIAL_FROM[name]], index["gust"])))
            else:
                deps = " ".join(str(i) for i in sorted(load_deps))
            SubElement(initial, "Unknown", index=str(index[name]), dependencies=deps)
        return root

    # -- status channel -------------------------------------------------------
    @property
    def _status(self) -> int:
        """Worst status recorded since the front last asked (kept in the channel once bound)."""
        ch = self._channel
        return ch.status if ch is not None else self._status_value

    @_status.setter
    def _status(self, value: int) -> None:
        if self._channel is not None:
            self._channel.status = value
        else:
            self._status_value = value

    def _under_front(self) -> bool:
        return sys.platform.startswith("linux") and bool(self._build.get("status_front"))

    def _bind_channel(self, address: str) -> None:
        """Use the front's channel at ``address`` (a decimal string), see :class:`_Channel`."""
        ch = _Channel.from_address(int(address))
        status = self._status
        ch.magic = 0
        ch.valid = 0
        ch.n = len(self._output_vrs)
        ch.vr[: ch.n] = self._output_vrs
        ch.status = status
        self._channel = ch
        ch.magic = CHANNEL_MAGIC

    def _publish(self, values) -> None:
        """Hand the outputs at the current state to the front (answered from memory until the
        front's next state-changing call)."""
        ch = self._channel
        if ch is not None:
            ch.value[: len(values)] = values
            ch.valid = 1

    def _fail(self, message: str) -> None:
        self._status = max(self._status, int(Fmi2Status.error))
        self._message = message
        self.log(message.replace("%", "%%"), Fmi2Status.error)

    def _warn(self, message: str) -> None:
        self._status = max(self._status, int(Fmi2Status.warning))
        self.log(message.replace("%", "%%"), Fmi2Status.warning)

    def _info(self, message: str) -> None:
        self.log(message.replace("%", "%%"), Fmi2Status.ok, "logAll")

    def _take_status(self) -> int:
        status, self._status = self._status, 0
        return status

    # -- FMI: life cycle ---------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        try:
            if not math.isfinite(start_time):
                self._fail(f"setupExperiment: start time must be finite, got {start_time!r}")
                return
            self._start_time = float(start_time)
        except Exception as exc:  # nothing may escape into pythonfmu
            self._fail(f"setupExperiment failed: {type(exc).__name__}: {exc}")

    def enter_initialization_mode(self):
        if self._phase == "instantiated":
            self._phase = "initialization"

    def exit_initialization_mode(self):
        try:
            if self._phase not in ("instantiated", "initialization"):
                self._fail(f"exitInitializationMode called in the {self._phase} phase")
                return
            t0 = time.perf_counter()
            self._session = self._make_session()
            self._pre_session = None
            self._phase = "step"
            s = self._session
            self._info(
                f"initialised in {1e3 * (time.perf_counter() - t0):.1f} ms: U = {s.U:.10g}, "
                f"{s.system.n} states (R = {s.spec.rom.n_modes}), lattice basis {s.basis_origin}"
            )
        except ValueError as exc:
            self._fail(f"invalid parameter: {exc}")
        except Exception as exc:
            self._fail(f"model set-up failed: {type(exc).__name__}: {exc}")

    def _parameter_values(self) -> dict:
        return {k: self._values[k] for k in PARAMETERS}

    def _make_session(self):
        """A session from the current values (re-using the one built for initial outputs)."""
        values = self._parameter_values()
        pre = self._pre_session
        if pre is not None and pre[0] == values and pre[1].t == self._start_time:
            session = pre[1]
        else:
            adapter = self._library()
            session = adapter.CoSimSession(values, self._search_dirs(), t0=self._start_time)
        session.set_inputs(self._values["force_ext"], self._values["moment_ext"], self._values["gust"])
        return session

    def do_step(self, current_time, step_size):
        try:
            if self._phase != "step":
                self._fail(
                    f"doStep called in the {self._phase} phase"
                    + (" (restore a state or reset the instance)" if self._phase == "error" else "")
                )
                return False
            if not (isinstance(step_size, float) and math.isfinite(step_size) and step_size > 0):
                self._fail(
                    f"doStep: the communication step size must be positive and finite, got {step_size!r}"
                )
                return False
            s = self._session
            if not self._warned_time and abs(current_time - s.t) > 1e-9 * max(1.0, abs(s.t)):
                self._warned_time = True
                self._warn(
                    f"doStep at tau = {current_time!r}, but the FMU is at tau = {s.t!r}; "
                    "continuing from the FMU's state"
                )
            s.advance(step_size)
            self._publish(s.output_values())
            return True
        except Exception as exc:
            self._phase = "error"
            if isinstance(exc, self._library().DivergenceError):
                self._fail(f"doStep stopped: {exc}")
            else:
                self._fail(f"doStep failed at tau = {self._session.t:.10g}: {type(exc).__name__}: {exc}")
            return False

    def terminate(self):
        self._phase = "terminated"

    # -- FMI: values ---------------------------------------------------------------
    def _variable(self, vr, kind: type):
        var = self.vars.get(vr)
        if var is None:
            raise KeyError(f"no variable has value reference {vr}")
        if not isinstance(var, kind):
            raise TypeError(f"variable {var.name} (value reference {vr}) is not of type {kind.__name__}")
        return var

    def _output(self, name: str) -> float:
        if self._session is not None:
            return self._session.output_values()[_OUTPUT_INDEX[name]]
        if name in INITIAL_FROM:  # before initialization: the initial conditions
            return float(self._values[INITIAL_FROM[name]])
        values = self._parameter_values()  # loads need the model: build it once
        if self._pre_session is None or self._pre_session[0] != values:
            adapter = self._library()
            self._pre_session = (
                values,
                adapter.CoSimSession(values, self._search_dirs(), t0=self._start_time),
            )
        pre = self._pre_session[1]
        pre.set_inputs(self._values["force_ext"], self._values["moment_ext"], self._values["gust"])
        return pre.output_values()[_OUTPUT_INDEX[name]]

    def _get(self, vrs, kind, convert, bad):
        try:
            return [convert(self._variable(vr, kind).getter()) for vr in vrs]
        except Exception as exc:
            if isinstance(exc, ValueError):
                self._fail(f"invalid parameter: {exc}")
            else:
                self._fail(f"get of {kind.__name__} values failed: {type(exc).__name__}: {exc}")
            return [bad] * len(vrs)

    def get_real(self, vrs):
        s = self._session
        if s is not None:  # the common request: outputs only
            slot = self._output_slot
            if all(vr in slot for vr in vrs):
                values = s.output_values()
                self._publish(values)
                return [values[slot[vr]] for vr in vrs]
        return self._get(vrs, Real, float, math.nan)

    def get_integer(self, vrs):
        if len(vrs) == 1 and vrs[0] == STATUS_VR:
            return [self._take_status()]
        return self._get(vrs, Integer, int, 0)

    def get_boolean(self, vrs):
        return self._get(vrs, Boolean, bool, False)

    def get_string(self, vrs):
        if len(vrs) == 1 and vrs[0] == MESSAGE_VR:
            return [self._message]
        try:
            for vr in vrs:
                self._variable(vr, String)
        except Exception as exc:
            self._fail(f"getString: {exc}")
        return [""] * len(vrs)

    def _set(self, vrs, values, kind):
        try:
            if len(vrs) != len(values):
                raise ValueError("value references and values differ in number")
            for vr, value in zip(vrs, values, strict=True):
                self._set_one(self._variable(vr, kind).name, value)
        except Exception as exc:
            self._fail(f"set of {kind.__name__} values failed: {type(exc).__name__}: {exc}")

    def _set_one(self, name: str, value) -> None:
        kind = self._kind[name]
        if kind == "output":
            self._fail(f"{name} is an output and cannot be set")
            return
        if kind == "input":
            value = float(value)
            if not math.isfinite(value):
                self._fail(
                    f"invalid input: {name} must be finite, got {value!r}; it stays {self._values[name]!r}"
                )
                return
            self._values[name] = value
            if self._session is not None:
                self._session.set_inputs(
                    self._values["force_ext"], self._values["moment_ext"], self._values["gust"]
                )
            return
        if self._phase in ("instantiated", "initialization") or self._session is None:
            self._values[name] = value  # validated at exitInitializationMode
            return
        if name != "U":
            if value != self._values[name]:
                self._fail(
                    f"{name} is a fixed parameter and cannot be changed after "
                    f"initialization (it stays {self._values[name]!r})"
                )
            return
        if self._phase == "terminated":
            self._fail("U cannot be changed after terminate")
            return
        old = self._session.U
        try:
            self._session.set_speed(value)
        except ValueError as exc:
            self._fail(f"invalid parameter: {exc}; U stays {old!r}")
            return
        except Exception as exc:
            self._fail(f"re-assembly at U = {value!r} failed: {type(exc).__name__}: {exc}; U stays {old!r}")
            return
        self._values["U"] = self._session.U
        if self._session.U != old:
            self._info(f"U changed from {old:.10g} to {self._session.U:.10g} at tau = {self._session.t:.10g}")

    def set_real(self, vrs, values):
        self._set(vrs, values, Real)

    def set_integer(self, vrs, values):
        self._set(vrs, values, Integer)

    def set_boolean(self, vrs, values):
        self._set(vrs, [bool(v) for v in values], Boolean)

    def set_string(self, vrs, values):
        # only under the front, which offers its own memory and refuses the reserved reference
        # from importers (pythonfmu's bare binary would pass any address on)
        if len(vrs) == 1 and vrs[0] == CHANNEL_VR and self._under_front():
            try:
                self._bind_channel(values[0])
            except Exception as exc:
                self._fail(f"binding the front's channel failed: {type(exc).__name__}: {exc}")
            return
        self._fail("the model has no String variables")

    # -- FMI: state ------------------------------------------------------------------
    def _get_fmu_state(self):
        try:
            adapter = self._library()
            meta = {
                "phase": self._phase,
                "values": dict(self._values),
                "start_time": self._start_time,
                "model": MODEL_NAME,
            }
            session = self._session.snapshot() if self._session is not None else None
            return adapter.FmuState(meta=meta, session=session)
        except Exception as exc:
            self._fail(f"getFMUstate failed: {type(exc).__name__}: {exc}")
            return None

    def _set_fmu_state(self, state):
        try:
            adapter = self._library()
            if isinstance(state, _SerializedState):
                try:
                    state = adapter.FmuState.from_bytes(state.data)
                except ValueError as exc:
                    self._fail(f"setFMUstate: {exc}")
                    return
            if not isinstance(state, adapter.FmuState):
                self._fail("setFMUstate: not a state of this FMU")
                return
            meta = state.meta
            if (
                meta.get("model") != MODEL_NAME
                or meta.get("phase") not in _PHASES
                or set(meta.get("values", {})) != set(self._values)
            ):
                self._fail("setFMUstate: the state was not written by this FMU")
                return
            if state.session is None:
                session = None
            elif self._session is not None and self._session.compatible(state.session):
                session = self._session
                session.restore(state.session)
            else:
                session = adapter.CoSimSession.from_state(state.session, self._search_dirs())
            self._session = session
            self._values = dict(meta["values"])
            self._phase = meta["phase"]
            self._start_time = float(meta["start_time"])
        except Exception as exc:
            self._fail(f"setFMUstate failed: {type(exc).__name__}: {exc}")

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        if isinstance(state, _SerializedState):
            return state.data
        try:
            return state.to_bytes()
        except Exception:  # reported as a bad state by setFMUstate
            return b""

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return _SerializedState(bytes(state))
