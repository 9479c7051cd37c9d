"""Time integration of the non-smooth aeroelastic system with event location at alpha = +-alpha_s.

The system and its regions are described in :mod:`airfoil_rom.piecewise`; the stepping is done by
the compiled kernel (``kernel/*.c``, :mod:`airfoil_rom.kernel_binding`, docs/kernel.md):

* in each region the linear part (A0 in the band, A_lin outside) and the input forcing are
  propagated exactly in the region's eigen-coordinates, and only the small cubic term
  eta_k d^3 (one scalar through the column e) is integrated, by exponential time differencing
  of fourth order (Cox & Matthews 2002, ETDRK4, Eqs. 26-29); linear and pure-freeplay systems
  (eta_k = 0) are propagated exactly (to rounding) between switching events;
* the crossings of alpha = +-alpha_s are located on the step's cubic Hermite interpolant of
  (alpha, alpha') and refined by Newton iterations on the integrator itself (safeguarded by
  bisection) to ~1e-15 rad; the step is split there and continues with the other region's
  dynamics. Grazing crossings inside one step (out and back in) are caught from the
  interpolant's interior extremum; a trajectory resting on a boundary is handled as well;
* every committed sub-step is checked against the divergence bounds (|alpha| <= 60 deg,
  |h| <= 100): :class:`DivergenceError`, with the state kept at the last good sub-step.

Inputs (force_ext, moment_ext, the gust g, flap_cmd) are held over each call of
:meth:`PiecewiseIntegrator.advance` or, after :meth:`PiecewiseIntegrator.set_input_rates`, vary
linearly (a first-order hold: u(t) = u0 + u1 (t - t_set)); the gust enters through the change of
variable y = y_hat + T_g g of :mod:`airfoil_rom.aeroelastic`, so a change of the gust keeps y_hat
(h and alpha continuous, q and the rates jump by T_g dg). With a convected gust (a system built
with ``gust_convected=True``) the kernel's delay line carries the leading-edge gust
(:meth:`PiecewiseIntegrator.set_leading_edge_gust`) to each collocation point after (x_i + 1)/U
and the integrator stops at every change of a point's value or slope. The flap command enters the
actuator's row only: beta and beta' are states, continuous across a step of the command.

References
----------
Cox, S.M., Matthews, P.C., 2002. Exponential time differencing for stiff systems. J. Comput.
Phys. 176, 430-455.
Henon, M., 1982. On the numerical computation of Poincare maps. Physica D 5, 412-414.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .aeroelastic import AeroelasticSystem
from .kernel_binding import CHANNELS, DIVERGED, OK, TOO_MANY_EVENTS
from .parameter_table import ALPHA_LIMIT, DEFAULT_STEP, H_LIMIT  # the divergence guard, h_max
from .parameters import check_range
from .piecewise import piecewise_system

__all__ = [
    "DivergenceError",
    "IntegratorState",
    "PiecewiseIntegrator",
    "DEFAULT_STEP",
    "ALPHA_LIMIT",
    "H_LIMIT",
]

_MAX_EVENTS_PER_STEP = 64


class DivergenceError(RuntimeError):
    """The motion left the model's range of validity (see ALPHA_LIMIT, H_LIMIT)."""


@dataclass
class IntegratorState:
    """Everything needed to continue a run bit for bit (see docs/kernel.md, "State layout").

    ``z`` are the eigen-coordinates of region ``region`` (complex, one per real mode or conjugate
    pair); the inputs are their values at ``t``. The optional fields are None when unused:
    ``input_rates`` the slopes of (force_ext, moment_ext, gust, flap_cmd); for a convected gust
    ``gust_points``/``gust_point_rates`` the gust at each collocation point and its slope,
    ``gust_line`` (U, t, value and slope of the last leading-edge knot, emission count),
    ``gust_line_points`` (per point: the pattern's spatial slope, governing knot, ramping flag),
    ``gust_knots`` (the knots in flight, 8 numbers each) and ``rate_window`` (the last advance's
    length and the point signals at its midpoint, for the central rate in the loads); for the
    uniform gust ``gust_hold``, the target of its first-order hold.
    """

    t: float
    region: int
    z: np.ndarray
    force_ext: float
    moment_ext: float
    n_events: int
    gust: float = 0.0
    flap_cmd: float = 0.0
    gust_points: np.ndarray | None = None
    input_rates: np.ndarray | None = None
    gust_point_rates: np.ndarray | None = None
    gust_line: np.ndarray | None = None
    gust_line_points: np.ndarray | None = None
    gust_knots: np.ndarray | None = None
    #: the uniform gust's first-order-hold target (None: no hold), :meth:`PiecewiseIntegrator.hold_gust`
    gust_hold: float | None = None
    #: [h, g_i(t - h/2) ...] of the central rate of the convected gust's point signals (None: off)
    rate_window: np.ndarray | None = None

    def check(self, system: AeroelasticSystem) -> None:
        """ValueError naming the first field that does not fit ``system``: shapes, dtypes,
        finiteness, the divergence bounds, the region against alpha, the inputs."""
        _check_state(self, system)


class PiecewiseIntegrator:
    """Advance the aeroelastic system through time, locating alpha = +-alpha_s exactly.

    Parameters
    ----------
    system : AeroelasticSystem
        The assembled system at one U.
    y0 : array_like
        Initial physical state (n,).
    h_max : float
        Largest internal step in tau (each advance is split into equal steps no longer).
    t0 : float
        Initial time.
    front_width : None, float or array_like, optional
        Convected gust only: a jump of the leading-edge gust reaches collocation point i as a
        linear ramp over this time (per point, or one for all), centred on its arrival. None (the
        default) is one element, dx/U (:attr:`AeroelasticSystem.gust_front_width`, also after a
        change of U: the ramp is one element long in space; docs/gust.md 4.6); 0 is a step.
    """

    def __init__(self, system: AeroelasticSystem, y0, h_max: float = DEFAULT_STEP, t0: float = 0.0,
                 front_width=None):  # fmt: skip
        self.h_max = check_range("h_max", h_max, 0.0, 10.0, lo_open=True)
        self._front_width = None
        if front_width is not None:
            if system.T_G is None:
                if np.any(np.asarray(front_width) != 0.0):
                    raise ValueError("front_width needs a system built with gust_convected=True")
            else:
                width = np.broadcast_to(np.asarray(front_width, dtype=float), system.x_colloc.shape)
                if not np.all(np.isfinite(width) & (width >= 0.0)):
                    raise ValueError(f"front_width must be finite and >= 0, got {front_width!r}")
                self._front_width = width.copy()
        self._gust_hold = None
        self._set_system(system)
        self._kernel.t = float(t0)
        self._kernel.set_physical_state(float(t0), _checked_state(system, y0))

    def _set_system(self, system: AeroelasticSystem) -> None:
        self.system = system
        self.piecewise = piecewise_system(system)
        self._kernel = self.piecewise.kernel(self.h_max, front_width=self._front_width)
        self.n_inputs = self._kernel.n_inputs

    # -- public state -----------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._kernel.t

    @t.setter
    def t(self, value: float) -> None:
        self._kernel.t = float(value)

    @property
    def region(self) -> int:
        return self._kernel.region

    @property
    def n_events(self) -> int:
        return self._kernel.n_events

    @property
    def z(self) -> np.ndarray:
        """The eigen-coordinates of the current region (a copy)."""
        return self._kernel.z()

    @property
    def y_hat(self) -> np.ndarray:
        """Current integrated state y_hat = y - T u (a fresh array)."""
        return self._kernel.y(hat=True)

    @property
    def y(self) -> np.ndarray:
        """Current physical state (a fresh array)."""
        return self._kernel.y()

    def _inputs(self) -> tuple[np.ndarray, np.ndarray]:
        return self._kernel.inputs()

    @property
    def force_ext(self) -> float:
        return float(self._inputs()[0][0])

    @property
    def moment_ext(self) -> float:
        return float(self._inputs()[0][1])

    @property
    def gust(self) -> float:
        return float(self._inputs()[0][2])

    @property
    def flap_cmd(self) -> float:
        return float(self._inputs()[0][3])

    @property
    def gust_points(self) -> np.ndarray | None:
        """The gust at each collocation point now (convected systems), else None."""
        return None if self._kernel.n_points == 0 else self._inputs()[0][CHANNELS:].copy()

    @property
    def leading_edge_gust(self) -> float:
        """The convected gust at the leading edge now (0 without the convected gust)."""
        if self._kernel.n_points == 0:
            return 0.0
        U, t_knot, value, rate, _ = self._kernel.line_state()[0]
        return float(value + rate * (self.t - t_knot))

    @property
    def leading_edge_gust_rate(self) -> float:
        """The convected gust's rate at the leading edge now (0 without the convected gust)."""
        if self._kernel.n_points == 0:
            return 0.0
        return float(self._kernel.line_state()[0][3])

    # -- inputs -------------------------------------------------------------------------------
    def set_inputs(self, force_ext=0.0, moment_ext=0.0, gust=0.0, flap_cmd=0.0, gust_points=None) -> None:
        """External generalised forces, the uniform gust g = w_g/U_inf and the flap command [rad],
        held until changed (their rates are set to zero).

        A change of the gust keeps y_hat, so h and alpha are continuous while q and the rates jump
        by T_g dg (the impulsive load of a sharp-edged gust); a change of the flap command changes
        only beta''. ValueError naming flap_cmd if it is non-zero and the system has no flap.
        ``gust_points``: the per-point gust (see :meth:`set_gust_points`), None to keep it.
        """
        flap_cmd = float(flap_cmd)
        if flap_cmd != 0.0 and self.system.flap is None:
            self.system.input_vector(flap_cmd=flap_cmd)  # raises, naming flap_cmd
        self._gust_hold = None
        if self._kernel.n_points == 0:  # the common case, without a round trip to the kernel
            u0, u1 = np.array([float(force_ext), float(moment_ext), float(gust), flap_cmd]), None
            if not np.all(np.isfinite(u0)):
                raise ValueError("the inputs must be finite")
            self._kernel.set_inputs(u0, u1)
            return
        u0, u1 = self._inputs()
        u0[:CHANNELS] = (float(force_ext), float(moment_ext), float(gust), flap_cmd)
        u1[:CHANNELS] = 0.0
        if gust_points is not None:
            u0[CHANNELS:] = self._checked_points(gust_points)
            u1[CHANNELS:] = 0.0
        self._set(u0, u1)

    def set_input_values(self, values: dict) -> None:
        """The values of some of the channels 0-3 ({channel: value}, checked by the caller), held
        from now on (their slopes zero); the other inputs, their slopes and a hold of the gust are
        kept unless the gust's channel is set."""
        u0, u1 = self._inputs()
        for c, v in values.items():
            u0[c], u1[c] = float(v), 0.0
        if 2 in values:
            self._gust_hold = None
        self._set(u0, u1)

    def set_input_rates(self, force_ext=0.0, moment_ext=0.0, gust=0.0, flap_cmd=0.0) -> None:
        """The inputs' slopes d/dtau from now on (each input linear: u(t) = u(now) + rate (t - now)),
        their values kept; a first-order hold of the gust (:meth:`hold_gust`) ends, its target
        becoming the gust's value now."""
        rates = [check_range(name, v, None, None) for name, v in (
            ("force_ext rate", force_ext), ("moment_ext rate", moment_ext), ("gust rate", gust),
            ("flap_cmd rate", flap_cmd))]  # fmt: skip
        if rates[3] != 0.0 and self.system.flap is None:
            raise ValueError("the flap_cmd rate needs a flap: the system has none (valid without a flap: 0)")
        self.set_input_rate_values(rates)

    def set_input_rate_values(self, rates, mask=(True,) * CHANNELS) -> None:
        """The slopes of the channels 0-3 where ``mask`` is true (checked by the caller), the others
        kept; a first-order hold of the gust ends if its channel is set (its target is the value now)."""
        u0, u1 = self._inputs()
        for c in range(CHANNELS):
            if mask[c]:
                u1[c] = rates[c]
        if mask[2] and self._gust_hold is not None:
            u0[2], self._gust_hold = self._gust_hold, None
        self._set(u0, u1)

    def hold_gust(self, target: float) -> None:
        """A causal first-order hold of the uniform gust (a host that gives no derivatives,
        docs/gust.md 4.3): over each following :meth:`advance` of length dt the gust goes linearly
        from its value at the step's start to ``target`` (slope (target - g)/dt), then stays; the
        samples carry that slope (the apparent mass of the ramp). Its value now is kept until the
        step: the hold is one step late. :meth:`set_inputs` or a gust rate ends it."""
        self._gust_hold = check_range("gust", target, None, None)

    @property
    def gust_hold(self) -> float | None:
        """The target of the uniform gust's first-order hold, or None."""
        return self._gust_hold

    def _set(self, u0, u1) -> None:
        if not (np.all(np.isfinite(u0)) and np.all(np.isfinite(u1))):
            raise ValueError("the inputs must be finite")
        self._kernel.set_inputs(u0, u1)

    def _checked_points(self, gust_points) -> np.ndarray:
        if self.system.T_G is None:
            raise ValueError("gust_points needs a system built with gust_convected=True")
        values = np.array(gust_points, dtype=float)
        M = self.system.T_G.shape[1]
        if values.shape != (M,) or not np.all(np.isfinite(values)):
            raise ValueError(f"gust_points must be {M} finite values (one per collocation point)")
        return values

    def set_gust_points(self, gust_points) -> None:
        """The gust (M,) = w_g/U_inf at each collocation point, held until the next front arrives
        (``gust_convected=True`` systems). As for the uniform gust, y_hat is kept."""
        u0, u1 = self._inputs()
        u0[CHANNELS:] = self._checked_points(gust_points)
        u1[CHANNELS:] = 0.0
        self._set(u0, u1)

    def set_leading_edge_gust(self, value: float, rate: float = 0.0) -> None:
        """The convected gust at the leading edge from now on, value + rate (tau - now): it reaches
        collocation point i after (x_i + 1)/U (the kernel's delay line)."""
        if self.system.T_G is None:
            raise ValueError("a leading-edge gust needs a system built with gust_convected=True")
        value = check_range("gust", value, None, None)
        rate = check_range("gust rate", rate, None, None)
        self._kernel.line_leading_edge(value, rate)

    # -- system and state ----------------------------------------------------------------------
    def set_system(self, system: AeroelasticSystem) -> None:
        """Switch to another system (e.g. a new U) and continue from the current physical state;
        the convected gust's fronts keep their positions on the chord and move on at the new U."""
        if system.n != self.system.n or (system.flap is None) != (self.system.flap is None):
            raise ValueError("the new system has a different state dimension")
        if (system.T_G is None) != (self.system.T_G is None):
            raise ValueError("the new system has another gust model (gust_convected)")
        old, y, t, n_events = self._kernel, self.y, self.t, self.n_events
        u0, u1 = old.inputs()
        line = old.line_state() if old.n_points else None
        self._set_system(system)
        k = self._kernel
        k.t = t
        k.set_inputs(u0, u1)
        if line is not None:
            k.set_line_state(*line)
            k.line_speed(system.U)
        k.set_physical_state(t, y)
        k.n_events = n_events

    def set_state(self, y, t: float | None = None) -> None:
        self._kernel.set_physical_state(self.t if t is None else float(t), _checked_state(self.system, y))

    def snapshot(self) -> IntegratorState:
        u0, u1 = self._inputs()
        k = self._kernel
        s = IntegratorState(self.t, self.region, self.z, *u0[:2].tolist(), self.n_events, *u0[2:4].tolist())
        if np.any(u1[:CHANNELS] != 0.0):
            s.input_rates = u1[:CHANNELS].copy()
        if k.n_points:
            s.gust_points = u0[CHANNELS:].copy()
            s.gust_point_rates = u1[CHANNELS:].copy()
            s.gust_line, s.gust_line_points, s.gust_knots = k.line_state()
            s.rate_window = k.rate_window()
        s.gust_hold = self._gust_hold
        return s

    def restore(self, s: IntegratorState) -> None:
        """Continue from ``s`` bit for bit; ValueError (naming the field) if it does not fit."""
        _check_state(s, self.system)
        k = self._kernel
        M = k.n_points
        u0 = np.concatenate([[s.force_ext, s.moment_ext, s.gust, s.flap_cmd], np.zeros(M)])
        u1 = np.zeros(CHANNELS + M)
        if s.input_rates is not None:
            u1[:CHANNELS] = s.input_rates
        if M:
            u0[CHANNELS:] = s.gust_points
            if s.gust_point_rates is not None:
                u1[CHANNELS:] = s.gust_point_rates
        k.t = float(s.t)
        k.set_inputs(u0, u1)
        k.set_raw_state(float(s.t), int(s.region), s.z)
        k.n_events = int(s.n_events)
        if M and s.gust_line is not None:
            k.set_line_state(s.gust_line, s.gust_line_points, s.gust_knots)
        if M:
            k.set_rate_window(s.rate_window)
        self._gust_hold = None if s.gust_hold is None else float(s.gust_hold)

    # -- stepping -------------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Advance exactly by dt (> 0) in steps no longer than h_max (and to each gust event)."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        target = self._gust_hold
        if target is None:
            self._raise(self._kernel.advance(dt))
            return
        u0, u1 = self._inputs()
        u1[2] = (target - u0[2]) / dt
        self._set(u0, u1)
        status = self._kernel.advance(dt)
        if status == OK:  # the end of the ramp is the target exactly; its slope stays for the loads
            u0, u1 = self._inputs()
            u0[2] = target
            self._kernel.set_inputs(u0, u1)
        self._raise(status)

    def _raise(self, status: int) -> None:
        if status == DIVERGED:
            raise self.divergence()
        if status == TOO_MANY_EVENTS:
            t = self._kernel.info.t
            raise RuntimeError(f"more than {_MAX_EVENTS_PER_STEP} switching events in one step at t = {t:g}")

    def divergence(self) -> DivergenceError:
        """The DivergenceError of the kernel's last failure (the state kept at the last good sub-step)."""
        info, y, s = self._kernel.info, self.y, self.system
        return DivergenceError(
            f"divergent motion at tau = {info.t:.6g}: the next internal step reaches |alpha| = "
            f"{math.degrees(abs(info.alpha)):.4g} deg, |h| = {abs(info.h):.4g} (bounds "
            f"{math.degrees(ALPHA_LIMIT):g} deg, {H_LIMIT:g}); the state is kept at alpha = "
            f"{math.degrees(y[s.i_alpha]):.4g} deg, h = {y[s.i_h]:.4g} (U = {s.U:g})"
        )

    def loads(self) -> tuple[float, float, float]:
        """(l, m, m_h) of Eq. (30) and the hinge moment now, from the kernel in eigen-coordinates:
        [l, m, m_h] = y Ly + y' Lyd + u Lu = Re(W z) + w_c g_c(alpha) + the constant of the region
        and the inputs (docs/kernel.md), as :meth:`AeroelasticSystem.loads` of (y, y', gust)."""
        return self._kernel.loads()

    def derivative(self, y: np.ndarray | None = None) -> np.ndarray:
        """y' now (from the kernel: Re(V (D z + e_t g_c + c)) + T u'), or of a given physical
        state y with the current inputs held."""
        if y is None:
            return self._kernel.derivative()
        y = np.asarray(y, dtype=float)
        u0, _ = self._inputs()
        f, m, g, b = u0[:CHANNELS].tolist()
        if self._kernel.n_points == 0:
            return self.system.derivative(y, f, m, g, b)
        return self.system.derivative_points(y, u0[CHANNELS:], force_ext=f, moment_ext=m, gust=g, flap_cmd=b)

    def simulate_rows(self, n_rows: int, dt: float, inputs=None):
        """(Y, Ydot, L) of n_rows outputs every dt in one kernel call (``inputs``: (n_rows, 4) held
        values of force_ext, moment_ext, gust, flap_cmd per interval, or None to keep them; with the
        gust's first-order hold, row by row through :meth:`advance`)."""
        if self._gust_hold is not None and inputs is None:
            k = self._kernel
            n = self.system.n
            Y, Yd, L = np.empty((n_rows, n)), np.empty((n_rows, n)), np.empty((n_rows, 3))
            for i in range(n_rows):
                self.advance(dt)
                Y[i], Yd[i], L[i] = k.y(), k.derivative(), k.loads()
            return Y, Yd, L
        status, done, Y, Yd, L = self._kernel.simulate(n_rows, dt, inputs)
        self._raise(status)
        return Y, Yd, L


def _checked_state(system: AeroelasticSystem, y) -> np.ndarray:
    """y as a float array, or ValueError: finite, the right shape, inside the divergence bounds."""
    y = np.asarray(y, dtype=float)
    if y.shape != (system.n,):
        raise ValueError(f"y0 must have shape ({system.n},), got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("y0 must be finite")
    a, h = y[system.i_alpha], y[system.i_h]
    if abs(a) > ALPHA_LIMIT:
        raise ValueError(
            f"alpha = {math.degrees(a):g} deg is outside its valid range "
            f"[{-math.degrees(ALPHA_LIMIT):g}, {math.degrees(ALPHA_LIMIT):g}] deg"
        )
    if abs(h) > H_LIMIT:
        raise ValueError(f"h = {h:g} is outside its valid range [{-H_LIMIT:g}, {H_LIMIT:g}] (h/b)")
    return y


def _array(s, name, shape, dtype=float, required=True):
    v = getattr(s, name)
    if v is None:
        if required:
            raise ValueError(f"integrator state: {name} is missing")
        return None
    if not isinstance(v, np.ndarray) or v.dtype != np.dtype(dtype) or v.shape != shape:
        got = getattr(v, "dtype", type(v).__name__), getattr(v, "shape", None)
        raise ValueError(
            f"integrator state: {name} must be a {np.dtype(dtype)} array of shape {shape}, got {got}"
        )
    if not np.all(np.isfinite(v)):
        raise ValueError(f"integrator state: {name} must be finite")
    return v


def _check_state(s: IntegratorState, system: AeroelasticSystem) -> None:
    pw = piecewise_system(system)
    for name in ("t", "force_ext", "moment_ext", "gust", "flap_cmd"):
        v = getattr(s, name)
        if (
            not isinstance(v, (float, int, np.floating, np.integer))
            or isinstance(v, bool)
            or not math.isfinite(v)
        ):
            raise ValueError(f"integrator state: {name} must be a finite number, got {v!r}")
    if not isinstance(s.n_events, (int, np.integer)) or isinstance(s.n_events, bool) or s.n_events < 0:
        raise ValueError(f"integrator state: n_events must be a non-negative integer, got {s.n_events!r}")
    if s.flap_cmd != 0.0 and system.flap is None:
        raise ValueError("integrator state: flap_cmd must be 0 without a flap")
    valid = (1,) if pw.single_region else (-1, 0, 1)
    if not isinstance(s.region, (int, np.integer)) or isinstance(s.region, bool) or s.region not in valid:
        raise ValueError(f"integrator state: region must be one of {valid}, got {s.region!r}")
    D = pw.basis(s.region).D
    kept = D[D.imag >= 0]
    z = _array(s, "z", kept.shape, complex)
    if np.any(z.imag[kept.imag == 0.0] != 0.0):
        raise ValueError("integrator state: z of a real mode must be real")
    y_hat = (_folded_V(pw, s.region) @ z).real
    alpha, h = y_hat[system.i_alpha], y_hat[system.i_h]
    if not (abs(alpha) <= ALPHA_LIMIT and abs(h) <= H_LIMIT):
        raise ValueError(f"integrator state: alpha = {alpha:g}, h = {h:g} outside the divergence bounds")
    tol = 1e-12 + 1e-9 * pw.alpha_s
    b = pw.alpha_s
    if (
        not pw.single_region
        and not {1: alpha >= b - tol, 0: abs(alpha) <= b + tol, -1: alpha <= -b + tol}[s.region]
    ):
        raise ValueError(
            f"integrator state: region {s.region} does not contain alpha = {alpha:g} (alpha_s = {b:g})"
        )
    _array(s, "input_rates", (CHANNELS,), required=False)
    M = pw.n_points
    if s.gust_hold is not None:
        v = s.gust_hold
        number = isinstance(v, (float, int, np.floating, np.integer)) and not isinstance(v, bool)
        if not (number and math.isfinite(v)):
            raise ValueError(f"integrator state: gust_hold must be a finite number, got {v!r}")
        if M:
            raise ValueError("integrator state: gust_hold (the uniform gust's hold) needs the uniform gust")
    if M == 0:
        names = ("gust_points", "gust_point_rates", "gust_line", "gust_line_points", "gust_knots")
        for name in names + ("rate_window",):
            if getattr(s, name) is not None:
                raise ValueError(f"integrator state: {name} needs a system with the convected gust")
        return
    w = _array(s, "rate_window", (M + 1,), required=False)
    if w is not None and not w[0] > 0.0:
        raise ValueError(f"integrator state: rate_window's step must be positive, got {w[0]!r}")
    _array(s, "gust_points", (M,))
    _array(s, "gust_point_rates", (M,), required=False)
    if s.gust_line is not None:
        _array(s, "gust_line", (5,))
        _array(s, "gust_line_points", (3 * M,))
        knots = s.gust_knots
        if not isinstance(knots, np.ndarray) or knots.ndim != 2 or knots.shape[1] != 8:
            raise ValueError("integrator state: gust_knots must be an array of shape (k, 8)")
        _array(s, "gust_knots", knots.shape)


def _folded_V(pw, r: int) -> np.ndarray:
    basis = pw.basis(r)
    keep = basis.D.imag >= 0
    return basis.V[:, keep] * np.where(basis.D.imag[keep] > 0, 2.0, 1.0)
