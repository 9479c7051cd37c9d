"""Is a decoded FMU state one that this model could have reached? The checks of its content.

:mod:`.state_codec` checks the *form* of a serialised state (sizes, JSON structure, dtypes,
shapes); :func:`check_integrator_state` checks its *content* against the model it is to be
restored into. The integrator's own validation (:meth:`airfoil_rom.integrator.IntegratorState.check`:
types, shapes, finiteness, the real modes' coordinates exactly real, the divergence bounds, the
region against alpha, the convected gust's fields only with the convected gust) comes first; the
checks here add what only the FMU knows: the inputs (and the uniform gust's hold target, the rate
window's values) inside the FMU's ranges and the convected gust's delay line consistent with the
time and the speed of the run. Each raises ValueError
naming the first field that no run of the model could have produced.
"""

from __future__ import annotations

import math

import numpy as np

from ..integrator import ALPHA_LIMIT, H_LIMIT, IntegratorState, PiecewiseIntegrator
from .spec import FLAP_CMD_LIMIT, GUST_LIMIT, INPUT_LIMIT

#: Relative tolerance, in time, of a knot of the delay line against the state's time: knots are
#: emitted at the time of a communication point, and arrivals within 1e-12 max(1, |t|) of a step's
#: end arrive with it (docs/kernel.md); 1e-9 leaves room for other CPUs' rounding.
TIME_TOLERANCE = 1e-9

# the columns of IntegratorState.gust_knots (kernel/gustline.c) and of gust_line
_K_T, _K_X, _K_VALUE, _K_NEXT = 0, 1, 2, 5
_L_U, _L_T, _L_VALUE = 0, 1, 2


def _within(name: str, value: float, limit: float) -> None:
    if not abs(value) <= limit:
        raise ValueError(f"{name} = {value!r} is outside what a run can reach [{-limit:g}, {limit:g}]")


def _check_inputs(s: IntegratorState, system) -> None:
    _within("force_ext", s.force_ext, INPUT_LIMIT)
    _within("moment_ext", s.moment_ext, INPUT_LIMIT)
    _within("gust", s.gust, GUST_LIMIT)
    _within("flap_cmd", s.flap_cmd, FLAP_CMD_LIMIT)
    if s.gust_hold is not None:
        _within("the gust's hold target", float(s.gust_hold), GUST_LIMIT)
    if s.input_rates is not None and s.input_rates[3] != 0.0 and system.flap is None:
        raise ValueError("the flap_cmd rate must be 0 without a flap")
    if system.T_G is None:
        return
    if s.gust != 0.0:
        raise ValueError("with a convected gust the uniform gust must be 0")
    if s.gust_points is None:
        raise ValueError("the model convects the gust but the state has no gust_points")
    if np.max(np.abs(s.gust_points), initial=0.0) > GUST_LIMIT:
        raise ValueError(f"gust_points exceed the gust's range [{-GUST_LIMIT:g}, {GUST_LIMIT:g}]")
    if s.input_rates is not None and s.input_rates[2] != 0.0:
        raise ValueError("with a convected gust the uniform gust's rate must be 0")
    if s.rate_window is not None and np.max(np.abs(s.rate_window[1:]), initial=0.0) > GUST_LIMIT:
        raise ValueError("the rate window's gust values exceed the gust's range")


def _check_delay_line(s: IntegratorState, system) -> None:
    """The delay line (gust_line, gust_knots) of a convected gust: moving at the model's U, its
    leading-edge value in range, and every knot in flight emitted no later than the state's time,
    of a value in range and heading for a collocation point."""
    if s.gust_line is None:
        return
    line, knots = s.gust_line, s.gust_knots
    if line[_L_U] != system.U:
        raise ValueError(f"the convected gust moves at U = {line[_L_U]!r}, the model at {system.U!r}")
    t_max = s.t + TIME_TOLERANCE * max(1.0, abs(s.t))
    if line[_L_T] > t_max:
        raise ValueError("the leading-edge gust changed after the state's time")
    _within("the leading-edge gust", float(line[_L_VALUE]), GUST_LIMIT)
    if knots is None or knots.size == 0:
        return
    if np.any(knots[:, _K_T] > t_max):
        raise ValueError("a gust change in flight was emitted after the state's time")
    if np.max(np.abs(knots[:, _K_VALUE]), initial=0.0) > GUST_LIMIT:
        raise ValueError("a gust change in flight is outside the gust's range")
    nxt = knots[:, _K_NEXT]
    M = system.x_colloc.size
    if np.any(nxt < 0) or np.any(nxt >= M) or np.any(nxt != np.floor(nxt)):
        raise ValueError(f"a gust change in flight has a next point outside [0, {M})")
    if np.any(knots[:, _K_X] < -1.0 - TIME_TOLERANCE):
        raise ValueError("a gust change in flight starts ahead of the leading edge")


def check_integrator_state(s: IntegratorState, integrator: PiecewiseIntegrator) -> None:
    """ValueError unless ``s`` is a state that ``integrator`` (its system, at its U) could reach.

    After the checks of the fields, ``s`` is restored into a scratch integrator of the same system
    (the kernel's own checks of the delay line's records run there), never into ``integrator``
    itself, whose state may be one no restore would take (e.g. the last good state of a
    divergent run).
    """
    if not isinstance(s, IntegratorState):
        raise ValueError("not an integrator state")
    system = integrator.system
    s.check(system)  # the integrator's own validation, first: types, shapes, bounds, region
    _check_inputs(s, system)
    _check_delay_line(s, system)
    scratch = PiecewiseIntegrator(system, np.zeros(system.n), h_max=integrator.h_max)
    try:
        scratch.restore(s)
        y = scratch.y
    except Exception as exc:  # the kernel refuses what the checks above let through
        raise ValueError(f"the integrator refuses the state ({type(exc).__name__}: {exc})") from None
    if not np.all(np.isfinite(y)):
        raise ValueError("the state is not finite")
    alpha, h = float(y[system.i_alpha]), float(y[system.i_h])
    if abs(alpha) > ALPHA_LIMIT or abs(h) > H_LIMIT:
        raise ValueError(
            f"the state is beyond the divergence bounds: alpha = {math.degrees(alpha):.6g} deg, h = {h:.6g} "
            f"(bounds {math.degrees(ALPHA_LIMIT):g} deg, {H_LIMIT:g})"
        )
