"""One co-simulation run of the aeroelastic model: the library side of the FMU.

:class:`CoSimSession` holds the assembled system and the integrator; inputs held between
calls, a change of the speed U that continues from the current state, outputs, and
snapshot/restore (:class:`SessionState`) that continue bit for bit.

Time is tau = omega_alpha t throughout.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from ctypes import addressof as ctypes_address
from dataclasses import dataclass

import numpy as np

from ..aeroelastic import AeroelasticSystem, aeroelastic_system, inv_inertia
from ..integrator import IntegratorState, PiecewiseIntegrator
from ..kernel_binding import OutputMap
from ..lattice_basis import lattice_basis
from ..parameters import check_finite, check_range
from .spec import (
    _TABLE,
    FLAP_CMD_LIMIT,
    GUST_LIMIT,
    INPUT_LIMIT,
    OUTPUT_NAMES,
    _canonical,
    validate_parameters,
)


@dataclass(frozen=True)
class SessionState:
    """Everything a :class:`CoSimSession` needs to continue bit for bit.

    ``parameters`` holds every parameter (with the current U); ``integrator``
    the integrator's state (time, region, modal coordinates z, inputs and their rates,
    event count and, with gust_convected = true, the per-point gust and the knots of the delay
    line in flight: the kernel carries the delay line, so it is part of the integrator's state).
    """

    parameters: dict
    integrator: IntegratorState


class CoSimSession:
    """One co-simulation run of the aeroelastic model.

    Parameters
    ----------
    values : every entry of :data:`PARAMETER_KINDS` (see :func:`parameter_defaults`).
    search_dirs : read-only folders searched for a shipped lattice basis
        before the user cache (see :func:`airfoil_rom.lattice_basis`).
    t0 : initial time tau.

    Raises ValueError, naming the parameter, for any invalid value.
    """

    def __init__(self, values: Mapping, search_dirs: Iterable = (), t0: float = 0.0):
        self.spec = validate_parameters(values)
        self.search_dirs = tuple(str(d) for d in search_dirs)
        self._values = _canonical(values)
        spec = self.spec
        self.basis = lattice_basis(spec.lattice, search_dirs=self.search_dirs)
        self.spec = spec = spec.resolved(self.basis)  # n_modes = 0: the lattice's automatic R
        self.system = self._assemble(spec.U)
        y = self.system.initial_state(spec.h0, spec.alpha0, spec.hdot0, spec.alphadot0)
        t0 = check_finite("start time", t0)
        self.integrator = PiecewiseIntegrator(self.system, y, h_max=spec.max_step, t0=t0)
        self._output_map = _output_map(self.system)
        self._outputs: tuple[float, list[float]] | None = None  # (t, the outputs at t)

    def _assemble(self, U: float) -> AeroelasticSystem:
        spec = self.spec
        return aeroelastic_system(
            U,
            section=spec.section,
            stiffness=spec.stiffness,
            lattice=spec.lattice,
            rom=spec.rom,
            flap=spec.flap,
            gust_convected=spec.gust_convected,
        )

    # -- state ----------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.integrator.t

    @property
    def U(self) -> float:
        return self.system.U

    @property
    def basis_origin(self) -> str:
        """Where the lattice basis came from: "shipped", "disk", "built" or "memory"."""
        return self.basis.origin

    def parameters(self) -> dict:
        """The parameter values, with the current U."""
        return dict(self._values, U=self.system.U)

    # -- inputs ---------------------------------------------------------------
    def _checked_input(self, name: str, value) -> float:
        # generous bounds: a generalised force of 1 already deflects the spring by 1 rad, a gust of
        # 1 is a 45 deg gust angle; beyond them the inputs would only overflow the state
        value = check_range(name, value, -_INPUT_LIMITS[name], _INPUT_LIMITS[name])
        if name == "flap_cmd" and value != 0.0 and self.spec.flap is None:
            raise ValueError(
                f"flap_cmd = {value:g} needs the flap: set the parameter flap = true (flap = false is "
                "the paper's model without a flap, where flap_cmd must be 0)"
            )
        return value

    def set_inputs(
        self, force_ext: float, moment_ext: float, gust: float = 0.0, flap_cmd: float = 0.0
    ) -> None:
        """External generalised forces (Eq. 6), the gust w_g/U_inf and the flap command [rad]
        (flap_cmd must be 0 without the flap), all held from now on, their derivatives ended: the
        inputs at the start of a run (a change of the uniform gust is a step here; during a run
        the FMU sets each input by :meth:`set_input`)."""
        values = dict(force_ext=force_ext, moment_ext=moment_ext, gust=gust, flap_cmd=flap_cmd)
        f, m, g, b = (self._checked_input(name, v) for name, v in values.items())
        if not self.spec.gust_convected:
            self.integrator.set_inputs(f, m, g, b)
        else:  # the leading-edge gust: the kernel's delay line carries it to the points
            self.integrator.set_inputs(f, m, 0.0, b)
            self.integrator.set_leading_edge_gust(g)
        self._outputs = None

    def set_input(self, name: str, value: float) -> None:
        """One input's value, which ends its derivative (docs/gust.md 4.1): force_ext, moment_ext,
        flap_cmd and the convected gust's leading-edge value are held from now on (a change of the
        gust there is a jump, spread over one element as it crosses each); the uniform gust, which
        has no front to spread a jump, goes by a causal first-order hold: linear from its value now
        to ``value`` over the next step (:meth:`PiecewiseIntegrator.hold_gust`)."""
        value = self._checked_input(name, value)
        integ, c = self.integrator, _CHANNEL[name]
        if name != "gust":
            integ.set_input_values({c: value})
        elif self.spec.gust_convected:
            integ.set_leading_edge_gust(value, 0.0)
        else:
            integ.hold_gust(value)
        self._outputs = None

    def set_input_rate(self, name: str, rate: float) -> None:
        """One input's first derivative d/dtau (FMI input derivatives of order 1): from now on the
        input is its value plus ``rate`` (t - now), until the next set of its value or its rate
        (a gust held by the first-order hold starts from the value set). With gust_convected = true
        the gust's rate is that of the leading-edge gust."""
        rate = check_finite(f"the derivative of {name}", rate)
        if name == "flap_cmd" and rate != 0.0 and self.spec.flap is None:
            raise ValueError(
                f"the derivative {rate:g} of flap_cmd needs the flap: set the parameter flap = true "
                "(flap = false is the paper's model without a flap, where flap_cmd must be 0)"
            )
        integ = self.integrator
        if name == "gust" and self.spec.gust_convected:
            integ.set_leading_edge_gust(integ.leading_edge_gust, rate)
        else:
            mask = [c == _CHANNEL[name] for c in range(4)]
            integ.set_input_rate_values([rate if m else 0.0 for m in mask], mask)
        self._outputs = None

    def set_input_rates(
        self, force_ext: float = 0.0, moment_ext: float = 0.0, gust: float = 0.0, flap_cmd: float = 0.0
    ) -> None:
        """:meth:`set_input_rate` of each input (zero rates: held from now on)."""
        for name, rate in zip(_INPUT_NAMES, (force_ext, moment_ext, gust, flap_cmd), strict=True):
            self.set_input_rate(name, rate)

    def input_values(self) -> dict[str, float]:
        """The inputs as the FMU reads them back: each where it is now (a ramp moves it), the uniform
        gust under the first-order hold its target (:func:`input_values_of` of the state)."""
        return input_values_of(self.integrator.snapshot(), self.spec.gust_convected)

    def _check_ramps(self, dt: float) -> None:
        """ValueError if an input's ramp would leave its range during the next step of length dt."""
        integ = self.integrator
        u0, u1 = integ._inputs()
        ends = {name: (u0[c], u0[c] + u1[c] * dt, u1[c]) for name, c in _CHANNEL.items()}
        if self.spec.gust_convected:
            v, r = integ.leading_edge_gust, integ.leading_edge_gust_rate
            ends["gust"] = (v, v + r * dt, r)
        elif integ.gust_hold is not None:
            ends["gust"] = (0.0, integ.gust_hold, 0.0)
        for name, (start, end, rate) in ends.items():
            lim = _INPUT_LIMITS[name]
            if not abs(end) <= lim:
                raise ValueError(
                    f"the derivative {rate:g} of {name} takes it from {start:g} to {end:g} at the end of the "
                    f"step, outside its valid range [{-lim:g}, {lim:g}]"
                )

    def set_speed(self, U: float) -> None:
        """Re-assemble the system at reduced velocity U and continue from the current state."""
        U = _TABLE["U"].check(U)
        if U == self.system.U:
            return
        system = self._assemble(U)
        self.integrator.set_system(system)  # gust fronts in flight keep their positions on the chord
        self.system = system
        self._output_map = _output_map(system)
        self._outputs = None

    # -- time -----------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance by exactly dt (DivergenceError at the documented bound): the inputs held or linear
        (their derivatives), the uniform gust without a derivative by its first-order hold.
        ValueError, with nothing done, if an input's ramp would leave its range."""
        dt = check_finite("communication step size", dt)
        if dt <= 0.0:
            raise ValueError(f"communication step size must be positive, got {dt:g}")
        self._check_ramps(dt)
        self._outputs = None
        self.integrator.advance(dt)

    def output_values(self) -> list[float]:
        """The outputs in the order of :data:`OUTPUT_NAMES`, now: the kernel's output map
        (``ak_outputs``, kernel/outputs.c, the one the FMU's doStep fast path runs too), computed
        once per state. The cache is keyed by the time as well, since the fast path advances the
        kernel without this object (every other change of the state clears it)."""
        t, cached = self.integrator.t, self._outputs
        if cached is None or cached[0] != t:
            cached = self._outputs = (t, self.integrator._kernel.outputs(self._output_map))
        return cached[1]

    # -- the pythonfmu front's doStep fast path (docs/fmi_host.md) ------------------------------
    def fast_path(self) -> dict | None:
        """What the front needs to advance this run's kernel by itself, or None while a step
        needs Python: an input with a slope (its ramp's range check and its read-back), the
        uniform gust's first-order hold still moving (a hold whose target is the value now and
        without slope does nothing the kernel's advance does not). The addresses are valid
        until the next call into the slave (the front disarms before every call that may change
        the run, and the slave arms again after it)."""
        integ = self.integrator
        kernel = integ._kernel  # the kernel object the integrator advances (replaced by set_system)
        u0, u1 = kernel.inputs()
        if np.any(u1[:4] != 0.0):
            return None
        if self.spec.gust_convected:
            if integ.leading_edge_gust_rate != 0.0:
                return None
        elif integ.gust_hold is not None and integ.gust_hold != u0[2]:
            return None
        held = ("force_ext", "moment_ext") + (("flap_cmd",) if self.spec.flap is not None else ())
        return {
            "kernel": kernel.handle,
            "output_map": ctypes_address(self._output_map),
            "info": kernel.info_address,
            "work": kernel.work_address,
            "max_step": self.spec.max_step,
            "n_inputs": kernel.n_inputs,
            # inputs whose set is set_input_values of one channel (the gust is not: its hold or line)
            "settable": [(name, _CHANNEL[name], _INPUT_LIMITS[name]) for name in held],
        }

    def forget_outputs(self) -> None:
        """The kernel's inputs were set by the front's fast path: the outputs are computed anew."""
        self._outputs = None

    def finish_failed_advance(self, status: int) -> None:
        """The end of a step the front's fast path took and the kernel did not finish (its
        ``status``: the motion diverged, too many events): the exception :meth:`advance` would
        have raised there, from the kernel's state and failure record (kept at the last good
        sub-step)."""
        self._outputs = None
        self.integrator._raise(status)

    def outputs(self) -> dict[str, float]:
        """h/b, alpha, their tau-rates, c_l, c_m (elastic axis), Qh, Qa of Eq. (6), the flap angle
        beta and the hinge moment coefficient c_h, now.

        The loads are those of :meth:`AeroelasticSystem.loads` (Eq. 30), evaluated in the
        integrator's eigen-coordinates (:meth:`PiecewiseIntegrator.loads`).
        """
        return dict(zip(OUTPUT_NAMES, self.output_values(), strict=True))

    # -- snapshots ------------------------------------------------------------
    def snapshot(self) -> SessionState:
        return SessionState(parameters=self.parameters(), integrator=self.integrator.snapshot())

    def compatible(self, state: SessionState) -> bool:
        """True if ``state`` differs from this session at most in U (so restore() applies)."""
        mine, theirs = self.parameters(), dict(state.parameters)
        mine.pop("U")
        theirs.pop("U", None)
        return mine == theirs

    def restore(self, state: SessionState) -> None:
        """Continue from ``state`` (same parameters but for U; else use :meth:`from_state`)."""
        if not self.compatible(state):
            raise ValueError("the state belongs to a model with other fixed parameters")
        self.set_speed(state.parameters["U"])
        self.integrator.restore(state.integrator)
        self._outputs = None

    @classmethod
    def from_state(cls, state: SessionState, search_dirs: Iterable = ()) -> CoSimSession:
        """A new session continuing from ``state``."""
        session = cls(state.parameters, search_dirs=search_dirs, t0=state.integrator.t)
        session.integrator.restore(state.integrator)
        return session


_INPUT_NAMES = ("force_ext", "moment_ext", "gust", "flap_cmd")
#: each input's channel in the kernel (kernel_binding: 0 force_ext, 1 moment_ext, 2 gust, 3 flap_cmd)
_CHANNEL = {name: c for c, name in enumerate(_INPUT_NAMES)}
_INPUT_LIMITS = {
    "force_ext": INPUT_LIMIT,
    "moment_ext": INPUT_LIMIT,
    "gust": GUST_LIMIT,
    "flap_cmd": FLAP_CMD_LIMIT,
}


def _output_map(system: AeroelasticSystem) -> OutputMap:
    """The kernel's output map of ``system`` (kernel/outputs.c)."""
    s = system
    i_beta = -1 if s.flap is None else s.i_beta
    return OutputMap(s.i_h, s.i_alpha, s.i_hdot, s.i_alphadot, i_beta, s.U, inv_inertia(s.section))


def input_values_of(state: IntegratorState, convected: bool) -> dict[str, float]:
    """The inputs of an integrator state as the FMU reads them back: force_ext, moment_ext and
    flap_cmd at the state's time; the gust the leading-edge gust (convected) or, under the uniform
    gust's first-order hold, its target."""
    out = {"force_ext": state.force_ext, "moment_ext": state.moment_ext, "flap_cmd": state.flap_cmd}
    if convected and state.gust_line is not None:
        _, t_knot, value, rate = state.gust_line[:4]
        out["gust"] = float(value + rate * (state.t - t_knot)) if rate else float(value)
    else:
        out["gust"] = state.gust if state.gust_hold is None else float(state.gust_hold)
    return {name: float(out[name]) for name in _INPUT_NAMES}
