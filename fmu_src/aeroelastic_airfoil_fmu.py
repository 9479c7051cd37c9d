"""AeroelasticAirfoil: an FMI 2.0 co-simulation FMU of the Zhao & Hu (2004) airfoil (pythonfmu slave).

The slave declares the variables of the library's table (:mod:`airfoil_rom.cosim.spec`, written
once there) and calls the library's co-simulation session (:mod:`airfoil_rom.cosim`); the FMI
plumbing (units, ModelStructure, life cycle, the front's channel, guarded get/set, FMU states,
private imports) is ``fmi_layer.py`` beside this script. ``python build_fmu.py`` builds the FMU.

Model: a typical section in plunge and pitch (freeplay + cubic pitch spring) coupled to a 2-D
unsteady vortex lattice reduced to R eigenmodes with a static correction; time tau = omega_alpha
t. Each step is integrated by the library's ETDRK4 integrator (internal steps <= ``max_step``,
alpha = +-alpha_s located exactly): with a constant step dt the FMU reproduces
``airfoil_rom.simulate(..., dt_out=dt, h_max=max_step, hold="causal")`` bit for bit (``hold="linear"``
for a host that gives the secant of each step as the input derivative).

Inputs: held over the steps or, with ``fmi2SetRealInputDerivatives`` of order 1
(canInterpolateInputs; the front passes the derivatives on as reserved value references), linear
until the next set of that input's value or derivative; set without a derivative during the run, the
uniform gust goes by a causal first-order hold over the next step (docs/gust.md). One fmi2DoStep takes at
most :data:`MAX_INTERNAL_STEPS` internal steps; a longer step is refused (fmi2Error, the run
goes on). Stepping is synchronous: fmi2CancelStep has nothing to cancel.

Speed: ``U_L`` (calculated parameter) is the linear flutter speed of the section, lattice
and ROM as set (ROM root locus, ``airfoil_rom.flutter_speed``), found at
fmi2ExitInitializationMode (the build's value for the default configuration, else about
0.03-0.1 s, cached per configuration); NaN with a warning if the root locus has no
crossing. ``speed_ratio`` > 0 wins over ``U``: it sets U = speed_ratio U_L at
initialization and, changed during the run, changes U exactly as a set of U does; U reads
back the U in use, and setting another U is an error until speed_ratio is 0 (the default:
U is used; 0 set during the run keeps the current U).

Host: CPython 3.10-3.13, Linux x86-64, numpy and scipy (a non-Python importer sets ``LD_PRELOAD``
to libpython, ``PYTHONHOME``, ``PYTHONPATH``). The bundled ``airfoil_rom`` and ``pythonfmu`` are
imported under private digest-derived names: a host's copy neither shadows them nor is touched.

Flap: ``flap`` = true adds a trailing-edge flap (hinge ``flap_hinge``) driven by a second-order
actuator (``flap_omega``, ``flap_zeta``) from the input ``flap_cmd``; outputs ``beta`` (the flap
angle) and ``hinge_moment`` (c_h, always: about the default hinge with the flap held at 0 when
flap = false). A stiff actuator costs nothing (the linear part is integrated exactly); a
bypassed, instantaneous flap is not offered: its rate would be an impulse in the downwash.

Gust: ``gust`` is w_g/U_inf, uniform over the chord (long-wavelength form) by default; with the
fixed parameter ``gust_convected`` = true it is the gust at the leading edge, frozen in the flow:
each of its changes reaches collocation point x_i after (x_i + 1)/U in tau (Kussner's sharp-edged
gust, Sears' sinusoidal gust) as a ramp one element long, the step being split at each event (the
kernel's delay line). The loads carry the gust's rate (docs/gust.md). The changes in flight, the
input derivatives and the central rate's window are part of the FMU state (get/set/serialize stay
exact); a change of U during the run lets them move on from where they are at the new speed.

Errors: nothing raises into pythonfmu. An invalid parameter (NaN, inf, out of range, an
n_modes that splits a complex pair of wake modes, a speed_ratio without flutter speed) is
fmi2Error at fmi2ExitInitializationMode or at the set of U / speed_ratio during the run,
the message naming the parameter and its valid range. A divergent motion (|alpha| = 60 deg
or |h/b| = 100) ends the run: fmi2DoStep returns fmi2Discard, fmi2GetBooleanStatus(fmi2Terminated)
is true, fmi2GetRealStatus(fmi2LastSuccessfulTime) the time reached and the outputs are those of
the last state inside the bounds. The instance stays usable for get, fmi2SetFMUstate,
fmi2Terminate, fmi2Reset and fmi2FreeInstance.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace


def _load_layer():
    """The ``fmi_layer`` beside this script, as ``_fmi_layer_<digest>`` (never another FMU's copy)."""
    path = Path(__file__).with_name("fmi_layer.py")
    name = "_fmi_layer_" + hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = module = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return sys.modules[name]


fmi_layer = _load_layer()

MODEL_NAME = "AeroelasticAirfoil"
#: Folders inside the FMU's resources.
PACKAGE_DIR = "airfoil_rom"
DATA_DIR = "airfoil_fmu_data"
BUILD_INFO = "build.json"
#: Most internal steps (of at most max_step) one fmi2DoStep takes: about 2-3 s here (22 us
#: each). A host's fmi2DoStep(c, 0, 1e9) is refused at once instead of running for days.
MAX_INTERNAL_STEPS = 100_000
#: The physics of the dependencies (the lists themselves come from the table, see to_xml):
#: outputs that depend on the inputs at the same instant (through the state derivative)
FEEDTHROUGH_OUTPUTS = ("lift", "moment", "Qh", "Qa", "hinge_moment")
#: outputs that the uniform gust input changes at once (the state offset y = y_hat + T_g gust)
GUST_FEEDTHROUGH = ("hdot", "alphadot")
#: parameters that act only on the stepping, not on the state at the start
STEPPING_ONLY = ("max_step",)
MODEL_DESCRIPTION = (
    "Aeroelastic typical-section airfoil in plunge and pitch with a freeplay + cubic pitch spring, "
    "coupled to a reduced-order (R-mode) continuous-time unsteady vortex-lattice model "
    "(Zhao & Hu, J. Sound Vib. 276 (2004) 491-510). Dimensionless: time is tau = omega_alpha t, "
    "lengths in semichords b, speed U = U_inf/(b omega_alpha). Runs in the importer's Python "
    "(numpy and scipy needed there)."
)


def load_library(resources) -> SimpleNamespace:
    """The library modules the FMU runs on: the bundled copies under a private name
    (:func:`fmi_layer.load_bundled`), or the installed ones without a bundle."""
    res = Path(resources) if resources else None
    digest = fmi_layer.read_json(res / DATA_DIR / BUILD_INFO).get("source_digest") if res else None
    package = res / PACKAGE_DIR if res else None

    def load(module):
        return fmi_layer.load_bundled(package, module, digest)

    return SimpleNamespace(
        spec=load("cosim.spec"),
        speed=load("cosim.speed"),
        session=load("cosim.session"),
        codec=load("cosim.state_codec"),
        check=load("cosim.state_check"),
        integrator=load("integrator"),
        kernel=load("kernel_binding"),
    )


class AeroelasticAirfoil(fmi_layer.Slave):
    """The FMU's slave class (see the module docstring)."""

    default_experiment = fmi_layer.DefaultExperiment(start_time=0.0, stop_time=1000.0, step_size=0.05)
    model_name = MODEL_NAME

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName, self.description = MODEL_NAME, MODEL_DESCRIPTION
        self.author, self.license = "airfoil-rom-fmu contributors", "MIT"
        res = Path(self.resources) if self.resources else None
        self._build = fmi_layer.read_json(res / DATA_DIR / BUILD_INFO) if res else {}
        self._search_dirs = [str(res / DATA_DIR)] if res else []
        self.version = self._build.get("library_version")
        self.channel_enabled = bool(self._build.get("status_front"))
        self._lib = lib = load_library(self.resources)
        fmi_layer.route_library_logging(lib.spec)
        self.state_type = lib.codec.FmuState
        self._session = self._pre_session = None  # the run; one built for initial outputs
        defaults = self._build.get("parameter_defaults") or lib.spec.parameter_defaults()
        self.values.update(defaults)
        if "U_flutter" in self._build:  # the build's U_L of the default configuration
            lib.speed.seed_flutter_speed(defaults, self._build["U_flutter"])
        getters = dict(U=self._speed, U_L=lambda: self._flutter_speed()[0])
        for v in lib.spec.declaration_order():  # later additions last: older value references stay
            output = v.causality == "output"
            self.declare(v, (lambda n=v.name: self._output(n)) if output else getters.get(v.name))
        names = {v.name for v in self.vars.values()}
        #: output -> the parameter that is its value at the start (h -> h0, ...)
        self._initial_from = {n: n + "0" for n in lib.spec.OUTPUT_NAMES if n + "0" in names}
        self._vr_of = vr_of = {v.name: vr for vr, v in self.vars.items()}
        self.output_vrs = [vr_of[n] for n in lib.spec.OUTPUT_NAMES]

    def to_xml(self, model_options: dict = dict()):  # noqa: B006 (pythonfmu's signature)
        """pythonfmu's model description plus UnitDefinitions and a complete ModelStructure whose
        dependency lists come from the table (a new parameter or input is in them at once)."""
        spec = self._lib.spec
        inputs = [v.name for v in spec.INPUTS]
        parameters = [v.name for v in spec.PARAMETERS if v.causality == "parameter"]
        acting = [p for p in parameters if p not in STEPPING_ONLY] + inputs
        outputs, initial = {}, {}
        for n in spec.OUTPUT_NAMES:
            outputs[n] = inputs if n in FEEDTHROUGH_OUTPUTS else ["gust"] if n in GUST_FEEDTHROUGH else []
            start = [self._initial_from[n]] if n in self._initial_from else acting
            initial[n] = start + (["gust"] if n in GUST_FEEDTHROUGH else [])
        initial["U_L"] = list(self._lib.speed.FLUTTER_PARAMETERS)
        return self.finish_model_description(super().to_xml(model_options), outputs, initial)

    # -- values the FMU derives -------------------------------------------------------
    def _parameters(self, **changes) -> dict:
        """The session's parameters as set (U before speed_ratio is applied)."""
        return dict({k: self.values[k] for k in self._lib.spec.PARAMETER_KINDS}, **changes)

    def _flutter_speed(self) -> tuple[float, str]:
        """(U_L, "") of the configuration as set, or (nan, why not); cached per configuration."""
        return self._lib.speed.linear_flutter_speed(self._parameters(), self._search_dirs)

    def _resolved(self, ratio=None, **changes) -> dict:
        """The session's parameters with U = speed_ratio U_L if speed_ratio > 0."""
        ratio = self.values["speed_ratio"] if ratio is None else ratio
        return self._lib.speed.resolve_speed(self._parameters(**changes), ratio, self._search_dirs)

    def _speed(self) -> float:
        """U as the model uses it: the session's, else speed_ratio U_L if speed_ratio > 0, else as set."""
        return self._session.U if self._session is not None else self._resolved()["U"]

    def _inputs(self):
        v = self.values
        return v["force_ext"], v["moment_ext"], v["gust"], v["flap_cmd"]

    def _new_session(self):
        """A session from the current values (re-using the one built for initial outputs)."""
        values, pre = self._resolved(), self._pre_session
        if pre is None or pre[0] != values or pre[1].t != self.start_time:
            session = self._lib.session.CoSimSession(values, self._search_dirs, self.start_time)
            pre = self._pre_session = (values, session)
        pre[1].set_inputs(*self._inputs())
        return pre[1]

    def _output(self, name: str) -> float:
        index = self._lib.spec.OUTPUT_NAMES.index(name)
        if self._session is not None:
            return self._session.output_values()[index]
        if name in self._initial_from:  # before initialization: the initial conditions
            return float(self.values[self._initial_from[name]])
        return self._new_session().output_values()[index]  # loads need the model: built once

    def cheap(self, var) -> bool:
        """Published in the channel: what needs no model build and no root locus."""
        name, run = var.name, self._session is not None
        if name == "U_L" or (name == "U" and not run and self.values["speed_ratio"] > 0):
            return run or self._lib.speed.known_flutter_speed(self._parameters()) is not None
        return run or var.causality.name != "output" or name in self._initial_from

    # -- model hooks of fmi_layer.Slave -------------------------------------------------
    def initialize(self):
        t0 = time.perf_counter()
        s, ratio, U_set = self._new_session(), self.values["speed_ratio"], self.values["U"]
        for name, rate in self.pending_rates.items():  # derivatives given before initialization
            s.set_input_rate(name, rate)
        self._session, self._pre_session, self.values["U"] = s, None, s.U
        self.pending_rates = {}
        U_L, why = self._flutter_speed()
        if ratio > 0 and s.U != U_set:
            self.info(f"speed_ratio = {ratio:g} sets U = {s.U:.10g} (the U set, {U_set!r}, is not used)")
        if not math.isfinite(U_L):
            self.warn(f"U_L is NaN: the root locus of this section has no flutter speed ({why})")
        self.info(
            f"initialised in {1e3 * (time.perf_counter() - t0):.1f} ms: U = {s.U:.10g}, "
            f"U_L = {U_L:.10g}, {s.system.n} states (R = {s.spec.rom.n_modes}), "
            f"lattice basis {s.basis_origin}"
        )

    def model_time(self):
        return self._session.t if self._session is not None else None

    def step(self, dt):
        max_step = self._session.spec.max_step
        n = max(1, math.ceil(dt / max_step - 1e-9))
        if n > MAX_INTERNAL_STEPS:
            raise fmi_layer.StepRefused(
                f"a communication step of {dt:g} needs {n:.3g} internal steps of at most max_step = "
                f"{max_step:g}; one fmi2DoStep takes at most {MAX_INTERNAL_STEPS} (split the step, or "
                "raise max_step)"
            )
        try:
            self._session.advance(dt)
        except ValueError as exc:  # an input's ramp would leave its range: nothing was done
            raise fmi_layer.StepRefused(str(exc)) from None
        finally:  # the inputs read back where their ramps are (also after a divergence)
            self._read_back_inputs()

    def _read_back_inputs(self) -> None:
        values = self._session.input_values()
        if any(values[n] != self.values[n] for n in values):
            self.values.update(values)
            vr_of = {v.name: vr for vr, v in self.vars.items()}
            self._store([vr_of[n] for n in values], [values[n] for n in values])

    def fast_path(self):
        """The front takes a plain step itself (fmi_layer.Slave.fast_path): the run's kernel when
        the session says a step needs nothing of Python (:meth:`CoSimSession.fast_path`)."""
        fast = self._session.fast_path() if self._session is not None else None
        if fast is None:
            return None
        entry = self._lib.kernel.entry_points()
        fast.update(advance=entry["ak_advance"], outputs=entry["ak_outputs"], time=entry["ak_time"])
        fast.update(get_inputs=entry["ak_get_inputs"], set_inputs=entry["ak_set_inputs"])
        vr_of = self._vr_of
        fast["settable"] = [(vr_of[name], c, limit) for name, c, limit in fast["settable"]]
        fast["step_limit"] = float(MAX_INTERNAL_STEPS)
        return fast

    def fast_inputs_changed(self):
        """The front set held inputs in the kernel: read them back, and the outputs anew."""
        self.values.update(self._session.input_values())
        self._session.forget_outputs()

    def finish_fast_step(self, status):
        try:
            self._session.finish_failed_advance(status)
        finally:
            self._read_back_inputs()

    def stops(self, exc):
        return isinstance(exc, self._lib.integrator.DivergenceError)

    def step_error(self, exc):
        return f"doStep failed at tau = {self._session.t:.10g}: {type(exc).__name__}: {exc}"

    def input_changed(self, name):
        """A set of an input ends its derivative; during the run the session takes it (the uniform
        gust by its first-order hold, :meth:`CoSimSession.set_input`)."""
        if self._session is not None:
            self._session.set_input(name, self.values[name])
        else:
            self.pending_rates.pop(name, None)

    def input_rate_changed(self, name, rate):
        """fmi2SetRealInputDerivatives of order 1: the input is linear from now on, until the next set
        of its value or derivative (:meth:`CoSimSession.set_input_rate`); before initialization
        kept for it."""
        if self._session is not None:
            self._session.set_input_rate(name, rate)
        elif name == "flap_cmd" and rate != 0.0 and not self.values["flap"]:
            raise ValueError(
                f"the derivative {rate:g} of flap_cmd needs the flap: set the parameter flap = true "
                "(flap = false is the paper's model without a flap, where flap_cmd must be 0)"
            )
        else:
            self.pending_rates[name] = rate

    def tune(self, name, value):
        """U or speed_ratio during the run: re-assemble at the new U, continue from the state."""
        s = self._session
        old, ratio = s.U, self.values["speed_ratio"]
        if name == "U" and ratio > 0 and value != old:
            self.fail(
                f"U is set by speed_ratio = {ratio:g} (U = speed_ratio U_L); "
                f"set speed_ratio = 0 to give U directly; U stays {old!r}"
            )
            return
        try:  # speed_ratio = 0: U stays where it is
            s.set_speed(self._resolved(value, U=old)["U"] if name == "speed_ratio" else value)
        except Exception as exc:
            failed = f"re-assembly at {name} = {value!r} failed: {type(exc).__name__}"
            self.fail(
                f"{'invalid parameter' if isinstance(exc, ValueError) else failed}: {exc}; U stays {old!r}"
            )
            return
        self.values[name], self.values["U"] = value, s.U
        if s.U != old:
            self.info(f"U changed from {old:.10g} to {s.U:.10g} at tau = {s.t:.10g}")

    def current_outputs(self):
        return self._session.output_values() if self._session is not None else None

    # -- FMU states (fmi_layer.Slave's hooks) -----------------------------------------------
    def snapshot(self):
        return self._session.snapshot() if self._session is not None else None

    def state_bytes_max(self) -> int:
        return self._lib.codec.max_state_bytes(self.values, any_configuration=self.phase in fmi_layer.PRE_RUN)

    def check_session(self, meta, session):
        """ValueError unless ``session`` (a SessionState) is one this instance could reach: its
        parameters those of ``meta``'s values, valid, U the one speed_ratio gives, the inputs
        the values', and the integrator's state (with the convected gust's delay line) checked by the library
        (:mod:`airfoil_rom.cosim.state_check`) against the model at the state's U."""
        lib, values, phase = self._lib, meta["values"], meta["phase"]
        if session is None:
            if phase in fmi_layer.PRE_RUN or phase == "terminated":
                return
            raise ValueError(f"a state in the {phase} phase must hold the model's state")
        if phase in fmi_layer.PRE_RUN:
            raise ValueError(f"a state in the {phase} phase has no model state")
        params = session.parameters
        differ = [k for k in lib.spec.PARAMETER_KINDS if params.get(k) != values[k]]
        if differ:
            raise ValueError(f"the state's model parameters differ from its variable values ({differ[0]})")
        lib.spec.validate_parameters(params)  # names an invalid one
        ratio = values["speed_ratio"]
        if ratio != 0.0 and lib.speed.resolve_speed(params, ratio, self._search_dirs)["U"] != params["U"]:
            raise ValueError(f"the state's U = {params['U']!r} is not speed_ratio U_L (speed_ratio {ratio})")
        integ = session.integrator
        held = lib.session.input_values_of(integ, bool(params["gust_convected"]))  # as read back
        for name in (v.name for v in lib.spec.INPUTS):
            if values[name] != held[name]:
                raise ValueError(f"the state's input {name} = {values[name]!r} is not the one it holds")
        if integ.t < meta["start_time"]:
            raise ValueError(f"the state's time {integ.t!r} is before its start time {meta['start_time']!r}")
        integrator = self._integrator_at(params, integ.t)
        lib.check.check_integrator_state(integ, integrator)

    def _integrator_at(self, params: dict, t: float):
        """The model's integrator at the parameters ``params`` (the run's if it has them)."""
        s = self._session
        if s is not None and s.parameters() == params:
            return s.integrator
        return self._lib.session.CoSimSession(params, self._search_dirs, t0=t).integrator

    def restore(self, state):
        if state is None:
            self._session = None
        elif self._session is not None and self._session.compatible(state):
            self._session.restore(state)
        else:
            self._session = self._lib.session.CoSimSession.from_state(state, self._search_dirs)
