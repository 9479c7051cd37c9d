"""FMI 2.0 plumbing shared by the project's pythonfmu slaves (AeroelasticAirfoil, PitchController).

A slave declares its variables (records of the library's variable tables,
:class:`airfoil_rom.cosim.spec.FmuVariable`) and calls its library; this module does the rest:

* the life cycle and guarded get/set of :class:`Slave`: every entry point catches its
  exceptions, records the worst status of the call and logs its message, and returns
  normally (pythonfmu would turn an exception into fmi2Fatal and free the instance);
* the shared memory :class:`Channel` of the native front (``fmu_src/fmi_front``): the slave's
  phase, the status of the current call, fmi2Terminated and fmi2LastSuccessfulTime, the
  largest serialized state, and the value of every variable it can give cheaply, so that the
  front answers fmi2Get* without a call into Python;
* FMU states: the meta part (phase, values, start time) checked against the instance before
  anything is restored (:meth:`Slave.check_state`), the rest by the model's hooks;
* logging: the slave's messages and the library's Python ``logging`` records during a call
  (:mod:`fmi_calls`) go to pythonfmu's log queue, which the front passes on under FMI 2.0's rules;
* the model description: units, min/max, UnitDefinitions, a complete ModelStructure and a
  statement of what the FMU does not provide (:mod:`fmi_description`; the GUID is the build's);
* private imports: the bundled library and the bundled ``pythonfmu`` are imported under
  digest-derived private names (:func:`load_bundled`), so that nothing of the FMU shadows
  the host's modules or stays in ``sys.modules`` under a public name.

A process may load several FMUs, so this module is never imported by its plain name: each
slave loads the copy beside its own script under ``_fmi_layer_<digest>`` (the slaves'
``_load_layer``), and two FMUs with different copies each run their own.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib
import importlib.util
import json
import math
import sys
from pathlib import Path


def source_digest(package: Path) -> str:
    """SHA-256 of a package's Python sources (relative paths and contents)."""
    h = hashlib.sha256()
    for f in sorted(Path(package).rglob("*.py")):
        h.update(f.relative_to(package).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def load_bundled(package: Path | None, module: str, digest: str | None = None):
    """The submodule ``module`` of the package folder ``package`` (e.g. resources/airfoil_rom).

    Imported under the private name ``_<package>_fmu_<digest>`` so that a package of the
    same name that the host has imported neither shadows it nor is touched; only the
    modules ``module`` needs are imported (the package's ``__init__`` is not run).
    Without a bundled copy (a slave used from the source tree), the installed package.
    """
    if package is None or not (Path(package) / f"{module.replace('.', '/')}.py").is_file():
        name = Path(package).name if package is not None else "airfoil_rom"
        return importlib.import_module(f"{name}.{module}")
    package = Path(package)
    name = f"_{package.name}_fmu_{(digest or source_digest(package))[:16]}"
    loaded = sys.modules.get(name)
    if loaded is None:
        spec = importlib.util.spec_from_file_location(
            name, package / "__init__.py", submodule_search_locations=[str(package)]
        )
        sys.modules[name] = importlib.util.module_from_spec(spec)
    elif str(package) not in loaded.__path__:
        # the same sources, loaded from another FMU's resources (which may be gone by now):
        # its submodules not imported yet are also looked for here (in subpackages too)
        for key, mod in list(sys.modules.items()):
            if (key == name or key.startswith(name + ".")) and hasattr(mod, "__path__"):
                mod.__path__.append(str(package.joinpath(*key.split(".")[1:])))
    try:
        return importlib.import_module(f"{name}.{module}")
    except BaseException:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            del sys.modules[key]
        raise


def _top_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(Path(folder).glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def _pythonfmu(module: str):
    """pythonfmu's ``module``: the copy bundled beside this file (in an FMU's resources) under a
    private name; the host's own pythonfmu if it has imported one with the same sources (the
    build, a host that builds FMUs); else the installed package (the source tree)."""
    bundled = Path(__file__).with_name("pythonfmu")
    host = sys.modules.get("pythonfmu")
    if (bundled / "fmi2slave.py").is_file():
        if host is None or _top_digest(Path(host.__file__).parent) != _top_digest(bundled):
            return load_bundled(bundled, module)
    return importlib.import_module(f"pythonfmu.{module}")


_enums, _variables = _pythonfmu("enums"), _pythonfmu("variables")
Fmi2Slave = _pythonfmu("fmi2slave").Fmi2Slave
DefaultExperiment = _pythonfmu("default_experiment").DefaultExperiment
Fmi2Causality, Fmi2Variability = _enums.Fmi2Causality, _enums.Fmi2Variability
Fmi2Initial, Fmi2Status = _enums.Fmi2Initial, _enums.Fmi2Status
Boolean, Integer, Real, String = _variables.Boolean, _variables.Integer, _variables.Real, _variables.String


def _load_beside(filename: str):
    """The module ``filename`` beside this one, as ``_<stem>_<digest>`` (never another FMU's copy)."""
    path = Path(__file__).with_name(filename)
    name = f"_{path.stem}_" + hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = module = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return sys.modules[name]


description = _load_beside("fmi_description.py")
UnitReal, BoundedInteger = description.variable_classes(Real, Integer)
states = _load_beside("fmi_states.py")
calls = _load_beside("fmi_calls.py")
_entry, _CURRENT, route_library_logging = calls.entry, calls.CURRENT, calls.route_library_logging
PHASES, PRE_RUN, SerializedState = states.PHASES, states.PRE_RUN, states.SerializedState

#: Reserved value reference on which the front hands over the address of its shared channel.
CHANNEL_VR = 0x7FFF0002
#: Reserved value reference of fmi2GetInteger with which the front asks the slave to check the
#: state object whose address it put in the channel's ``probe`` (1: accepted).
PROBE_VR = 0x7FFF0003
#: Reserved value references of fmi2SetReal with which the front passes on the input derivatives
#: of fmi2SetRealInputDerivatives (order 1, checked by the front): DERIVATIVE_VR_BASE + the input's vr.
DERIVATIVE_VR_BASE = 0x7FFF1000
#: The channel's tag ("ARF4": the fourth layout, with the doStep fast path), written by the slave
#: once it has bound it.
CHANNEL_MAGIC = 0x41524634
#: Variable slots in the channel (the model's variables, in ModelVariables order).
CHANNEL_SLOTS = 64
#: Output slots the front's doStep fast path writes (its SHIM_FAST_OUTPUTS).
FAST_OUTPUT_SLOTS = 16
#: Inputs the front's fast path may set in the kernel itself (its SHIM_FAST_INPUTS).
FAST_INPUT_SLOTS = 4

#: What the slaves do not provide: synchronous steps only (fmi2CancelStep has nothing to cancel),
#: no output or directional derivatives.
NOT_PROVIDED = {
    "canRunAsynchronuously": "false",
    "maxOutputDerivativeOrder": "0",
    "providesDirectionalDerivative": "false",
}

#: The log categories of the model description (fmi2SetDebugLogging chooses among them).
LOG_CATEGORIES = {
    "logStatusWarning": "warnings (always logged, whatever loggingOn)",
    "logStatusDiscard": "why a step was discarded (always logged)",
    "logStatusError": "errors: the cause of an fmi2Error (always logged)",
    "logStatusFatal": "fatal errors (always logged)",
    "logInfo": "what the FMU did: initialisation, speed changes, the lattice cache (with loggingOn)",
    "logAll": "every message",
}


class Channel(ctypes.Structure):
    """Memory shared with the native front (its ``Channel``, fmu_src/fmi_front/front.h: the same
    layout; the build checks the size). The front owns it (one per instance, freed with it);
    the slave keeps its phase, the current call's status, fmi2Terminated,
    fmi2LastSuccessfulTime, the largest serialized state and the published variable values
    there. The front clears ``valid`` before passing on any call that may change a value, and
    disarms the doStep fast path (``fast_kernel`` = 0), which :func:`fmi_calls.arm_fast_path` arms again."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("status", ctypes.c_int32),
        ("phase", ctypes.c_int32),
        ("terminated", ctypes.c_int32),
        ("last_time", ctypes.c_double),
        ("state_bytes_max", ctypes.c_uint64),
        ("probe", ctypes.c_uint64),
        ("n", ctypes.c_int32),
        ("info", ctypes.c_int32),
        ("valid", ctypes.c_uint8 * CHANNEL_SLOTS),
        ("value", ctypes.c_double * CHANNEL_SLOTS),
        *calls.fast_path_fields(FAST_OUTPUT_SLOTS, FAST_INPUT_SLOTS),  # fmi_calls.arm_fast_path
    ]


class StepRefused(ValueError):
    """A step the slave does not take (nothing changed): fmi2Error, and the run can go on."""


def read_json(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}


def declare(slave: Fmi2Slave, var, getter) -> None:
    """Register the table record ``var`` (name, causality, kind, description, unit, lo, hi,
    variability) with ``getter``; sets go through :meth:`Slave.set_value`."""
    causality = var.causality
    common = dict(causality=Fmi2Causality[causality], description=var.description, getter=getter)
    if causality in ("input", "output"):
        common["variability"] = Fmi2Variability.continuous
    else:
        common["variability"] = Fmi2Variability[var.variability]
        common["initial"] = Fmi2Initial.exact if causality == "parameter" else Fmi2Initial.calculated
    lo, hi = description.bounds(var)
    if var.kind == "real":
        sv = UnitReal(var.name, var.unit, lo, hi, **common)
    elif var.kind == "integer":
        sv = BoundedInteger(var.name, lo, hi, **common)
    else:
        sv = Boolean(var.name, **common)
    slave.register_variable(sv)


class Slave(states.StateMixin, calls.FastPathHooks, Fmi2Slave):
    """Base of the project's slaves: life cycle, guarded get/set, the channel, FMU states.

    A subclass declares its variables with :meth:`declare` (their values live in ``values``
    unless a getter is given) and implements the model's hooks: :meth:`initialize`
    (fmi2ExitInitializationMode; a ValueError is an invalid parameter), :meth:`step` (a
    :class:`StepRefused` leaves the run as it was, an exception for which :meth:`stops` is true
    ends it with fmi2Discard, any other with fmi2Error), :meth:`inputs_changed`, :meth:`tune` (a
    tunable parameter changed during the run), :meth:`cheap` (which values the channel gets)
    and, for FMU states, :meth:`snapshot`, :meth:`check_session`, :meth:`restore`,
    :meth:`state_bytes_max` and ``state_type`` (with ``to_bytes``/``from_bytes``). Nothing raises
    into pythonfmu: errors go to :meth:`fail`. ``channel_enabled`` (set in ``__init__``) lets
    the front bind the :class:`Channel`; only under the front, which refuses the reserved value
    reference from importers (pythonfmu's bare binary would pass any address on).
    """

    model_name = ""
    state_type = None
    log_categories = LOG_CATEGORIES

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.channel_enabled = False
        self._channel = None
        self._status_value = 0
        self._message = ""
        self._phase = "instantiated"
        self.output_vrs: list[int] = []  # the order of current_outputs()
        self.values: dict = {}
        self.pending_rates: dict = {}  # input derivatives set before initialization
        self.start_time, self._warned_time = 0.0, False

    def declare(self, var, getter=None) -> None:
        """Register ``var`` (see :func:`declare`); without ``getter``, its value is ``values[name]``."""
        if getter is None:
            self.values.setdefault(var.name, var.default)
        declare(self, var, getter or (lambda n=var.name: self.values[n]))

    # -- model hooks -------------------------------------------------------------
    def initialize(self) -> None:
        pass

    def step(self, dt: float) -> None:
        pass

    def stops(self, exc: Exception) -> bool:
        """True if ``exc`` from :meth:`step` means the model wants the simulation to end."""
        return False

    def model_time(self):
        """The model's time (a doStep at another time is warned about once), or None."""
        return None

    def inputs_changed(self) -> None:
        """Hook: an input changed (``values`` holds it); a ValueError refuses it (the old one stays)."""

    def input_changed(self, name: str) -> None:
        """Hook: the input ``name`` was set (``values`` holds it); a ValueError refuses it (the old
        one stays). By default :meth:`inputs_changed`."""
        self.inputs_changed()

    def input_rate_changed(self, name: str, rate: float) -> None:
        """Hook: the first derivative of the input ``name`` was set (fmi2SetRealInputDerivatives,
        through the front); a ValueError refuses it. By default refused: no input derivatives."""
        raise ValueError(f"{name}: this FMU takes no input derivatives")

    def tune(self, name: str, value) -> None:
        self.values[name] = value

    def step_error(self, exc: Exception) -> str:
        return f"doStep failed: {type(exc).__name__}: {exc}"

    def cheap(self, var) -> bool:
        """Whether the value of ``var`` is cheap to give now (then the channel gets it)."""
        return True

    def current_outputs(self):
        """Hook: the values of ``output_vrs`` now (a list), or None if there is no model yet."""
        return None

    @staticmethod
    def kind_of(var) -> str:
        return "real" if isinstance(var, Real) else "integer" if isinstance(var, Integer) else "boolean"

    @property
    def tunable_names(self) -> set:
        return {v.name for v in self.vars.values() if v.variability == Fmi2Variability.tunable}

    # -- phase and status ----------------------------------------------------------------
    @property
    def phase(self) -> str:
        return self._phase

    @phase.setter
    def phase(self, name: str) -> None:
        self._phase = name
        if self._channel is not None:
            self._channel.phase = PHASES[name]
            self._channel.terminated = int(name == "failed")

    @property
    def _status(self) -> int:
        """Worst status recorded since the front last looked (kept in the channel once bound)."""
        ch = self._channel
        return ch.status if ch is not None else self._status_value

    @_status.setter
    def _status(self, value: int) -> None:
        if self._channel is not None:
            self._channel.status = value
        else:
            self._status_value = value

    def log_text(self, message: str, status, category: str) -> None:
        """A message for the importer's log (the front escapes '%'; pythonfmu alone does not)."""
        self.log(message if self._channel is not None else message.replace("%", "%%"), status, category)

    def _record(self, status, message: str, category: str) -> None:
        self._status = max(self._status, int(status))
        self.log_text(message, status, category)

    def fail(self, message: str) -> None:
        self._message = message
        self._record(Fmi2Status.error, message, "logStatusError")

    def warn(self, message: str) -> None:
        self._record(Fmi2Status.warning, message, "logStatusWarning")

    def info(self, message: str) -> None:
        """An information message (category logInfo); not even queued when the front says the
        importer would not get it (pythonfmu keeps one string of every message it passes on)."""
        if self._channel is None or self._channel.info:
            self.log_text(message, Fmi2Status.ok, "logInfo")

    # -- the channel ------------------------------------------------------------------
    def _bind_channel(self, address: str) -> None:
        """Use the front's channel at ``address`` (a decimal string), see :class:`Channel`."""
        import numpy as np  # the models need it anyway

        ch = Channel.from_address(int(address))
        status = self._status
        ch.magic, ch.n = 0, len(self.vars)
        self._channel = ch
        self._value, self._valid = np.ctypeslib.as_array(ch.value), np.ctypeslib.as_array(ch.valid)
        self._out_slots = np.array(self.output_vrs, dtype=np.intp)
        ch.status = status
        self.phase = self._phase
        self.publish()
        ch.magic = CHANNEL_MAGIC

    def publish(self, outputs_only: bool = False) -> None:
        """Put the values that may have changed, and are cheap now, into the channel
        (:func:`fmi_calls.publish`), and arm or disarm the front's doStep fast path."""
        calls.publish(self, outputs_only)

    def _store(self, vrs, values) -> None:
        if self._channel is not None:
            self._value[vrs], self._valid[vrs] = values, 1

    # -- life cycle ----------------------------------------------------------------
    @_entry()
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if not (isinstance(start_time, (int, float)) and math.isfinite(start_time)):
            self.fail(f"setupExperiment: start time must be finite, got {start_time!r}")
            return
        if self.phase != "instantiated":  # (the front refuses the call first)
            self.fail(f"setupExperiment called in the {self.phase} phase")
            return
        self.start_time = float(start_time)

    @_entry()
    def enter_initialization_mode(self):
        if self.phase == "instantiated":
            self.phase = "initialization"
        else:
            self.fail(f"enterInitializationMode called in the {self.phase} phase")

    @_entry()
    def exit_initialization_mode(self):
        if self.phase not in PRE_RUN:
            self.fail(f"exitInitializationMode called in the {self.phase} phase")
            return False
        try:
            self.initialize()
        except ValueError as exc:
            self.fail(f"invalid parameter: {exc}")
            return False
        except Exception as exc:
            self.fail(f"model set-up failed: {type(exc).__name__}: {exc}")
            return False
        self.phase = "step"
        return True

    @_entry("outputs")
    def do_step(self, current_time, step_size):
        if self.phase != "step":
            restore = " (restore a state or reset the instance)" if self.phase in ("error", "failed") else ""
            self.fail(f"doStep called in the {self.phase} phase{restore}")
            return False
        if not (isinstance(step_size, float) and math.isfinite(step_size) and step_size > 0):
            self.fail(f"doStep: the communication step size must be positive and finite, got {step_size!r}")
            return False
        fast = calls.take_fast_status(self._channel)  # the front's fast path took it, the kernel stopped
        try:
            t = self.model_time()
            off = t is not None and abs(current_time - t) > 1e-9 * max(1.0, abs(t))
            if off and not fast and not self._warned_time:
                self._warned_time = True
                self.warn(
                    f"doStep at tau = {current_time!r}, but the FMU is at tau = {t!r}; "
                    "continuing from the FMU's state"
                )
            if fast:
                self.finish_fast_step(fast)
            else:
                self.step(step_size)
            return True
        except StepRefused as exc:
            self.fail(f"doStep refused: {exc}")
        except Exception as exc:
            if self.stops(exc):
                self.phase = "failed"
                self._record(Fmi2Status.discard, f"doStep stopped: {exc}", "logStatusDiscard")
            else:
                self.phase = "error"
                self.fail(self.step_error(exc))
        return False

    @_entry(None)
    def terminate(self):
        self.phase = "terminated"

    # -- values ----------------------------------------------------------------
    def variable(self, vr, kind: type):
        var = self.vars.get(vr)
        if var is None:
            raise KeyError(f"no variable has value reference {vr}")
        if not isinstance(var, kind):
            raise TypeError(f"variable {var.name} (value reference {vr}) is not of type {kind.__name__}")
        return var

    def _get(self, vrs, kind, convert, bad):
        try:
            values = [convert(self.variable(vr, kind).getter()) for vr in vrs]
        except Exception as exc:
            if isinstance(exc, ValueError):
                self.fail(f"invalid parameter: {exc}")
            else:
                self.fail(f"get of {kind.__name__} values failed: {type(exc).__name__}: {exc}")
            return [bad] * len(vrs)
        self._store(vrs, values)
        return values

    @_entry(None)
    def get_real(self, vrs):
        return self._get(vrs, Real, float, math.nan)

    @_entry(None)
    def get_integer(self, vrs):
        if len(vrs) == 1 and vrs[0] == PROBE_VR and self._channel is not None:
            return [self._check_probe()]
        return self._get(vrs, Integer, int, 0)

    @_entry(None)
    def get_boolean(self, vrs):
        return self._get(vrs, Boolean, bool, False)

    def get_string(self, vrs):
        try:
            for vr in vrs:
                self.variable(vr, String)
        except Exception as exc:
            self.fail(f"getString: {exc}")
        return [""] * len(vrs)

    def set_value(self, var, value) -> None:
        """One variable set by the importer: inputs must be finite; parameters are validated at
        initialization, after it only tunable ones change (through :meth:`tune`)."""
        name = var.name
        if var.causality == Fmi2Causality.input:
            value = float(value)
            if not math.isfinite(value):
                kept = self.values[name]
                self.fail(f"invalid input: {name} must be finite, got {value!r}; it stays {kept!r}")
                return
            old, self.values[name] = self.values[name], value
            try:
                self.input_changed(name)
            except ValueError as exc:  # refused by the model: the previous value acts, and reads back
                self.values[name] = old
                self.fail(f"invalid input: {exc}; it stays {old!r}")
        elif self.phase in PRE_RUN:
            self.values[name] = value  # validated at exitInitializationMode
        elif var.variability != Fmi2Variability.tunable:
            if not states.same(value, self.values[name]):
                self.fail(
                    f"{name} is a fixed parameter and cannot be changed after "
                    f"initialization (it stays {self.values[name]!r})"
                )
        elif self.phase != "step":
            self.fail(f"{name} cannot be changed in the {self.phase} phase")
        else:
            self.tune(name, value)

    def _set(self, vrs, values, kind):
        previous = getattr(_CURRENT, "slave", None)
        _CURRENT.slave = self
        inputs = True
        try:
            calls.sync_fast_inputs(self)
            if len(vrs) != len(values):
                raise ValueError("value references and values differ in number")
            for vr, value in zip(vrs, values, strict=True):
                var = self.variable(vr, kind)
                inputs = inputs and var.causality == Fmi2Causality.input
                if var.causality in (Fmi2Causality.output, Fmi2Causality.calculatedParameter):
                    self.fail(f"{var.name} is an {var.causality.name} and cannot be set")
                else:
                    self.set_value(var, value)
        except Exception as exc:
            self.fail(f"set of {kind.__name__} values failed: {type(exc).__name__}: {exc}")
        finally:
            _CURRENT.slave = previous
            if self._channel is not None:
                self.publish(outputs_only=inputs)
                if inputs:  # the set inputs' own values (a refused one keeps the old)
                    known = [vr for vr in vrs if vr in self.vars]
                    self._store(known, [self.values[self.vars[vr].name] for vr in known])

    def set_real(self, vrs, values):
        base = DERIVATIVE_VR_BASE
        if self._channel is not None and len(vrs) and all(base <= vr < base + CHANNEL_SLOTS for vr in vrs):
            self._set_derivatives([vr - base for vr in vrs], values)
            return
        self._set(vrs, values, Real)

    def _set_derivatives(self, vrs, values) -> None:
        """fmi2SetRealInputDerivatives of order 1 (checked by the front): ``fmi_calls.set_derivatives``."""
        calls.set_derivatives(self, vrs, values, lambda vr: self.variable(vr, Real), Fmi2Causality.input)

    def set_integer(self, vrs, values):
        self._set(vrs, values, Integer)

    def set_boolean(self, vrs, values):
        self._set(vrs, [bool(v) for v in values], Boolean)

    def set_string(self, vrs, values):
        linux = sys.platform.startswith("linux")
        if len(vrs) == 1 and vrs[0] == CHANNEL_VR and self.channel_enabled and linux:
            try:
                self._bind_channel(values[0])
            except Exception as exc:
                self.fail(f"binding the front's channel failed: {type(exc).__name__}: {exc}")
            return
        self.fail("the model has no String variables")

    # -- FMU states (fmi_states.StateMixin) and the model description -------------------
    _get_fmu_state = _entry(None)(states.StateMixin._get_fmu_state)
    _set_fmu_state = _entry()(states.StateMixin._set_fmu_state)

    def finish_model_description(self, root, outputs: dict, initial: dict):
        """pythonfmu's model description with UnitDefinitions, a complete ModelStructure
        (``outputs``/``initial``: name -> the names it depends on) and what it does not provide."""
        units = {v.unit for v in self.vars.values() if isinstance(v, UnitReal)}
        index = {v.name: vr + 1 for vr, v in self.vars.items()}  # 1-based, in ModelVariables order
        for flag, value in NOT_PROVIDED.items():  # FMI's defaults, said out loud
            root.find("CoSimulation").set(flag, value)
        return description.finish(root, index, units, outputs, initial)
